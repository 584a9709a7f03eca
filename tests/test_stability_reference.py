"""The hard cases of issue 7 on the float64 reference and the exact values.

Each case asserts no NaN/Inf and agreement with the exact value inside a
Šidák-corrected z bound (family-wise false-positive rate 1% over this
module's comparisons). Cases: kernels from far below a triangle's size to far
above the object, grazing probes at the terminator, slabs down to 1e-6 Rm,
coordinates translated by 1e6 mm, lobe weights 1e8 apart.
"""

from __future__ import annotations

import numpy as np
import pytest

from reference.exact import exact_value
from reference.lobes import BurleyLobe, CubicLobe, GaussianLobe
from reference.profile import Profile, parse_profile
from reference.render import estimate_point
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene, parse_scene
from metrics.sidak import sidak_z

SAMPLES = 20_000
MIS = Strategy("mis-uniform", "mis", "all")
CASES = 6 + 4 + 3 + 5 + 6 + 2  # the assert_agrees calls of this module's parametrisations
Z_BOUND = sidak_z(0.01, 3 * CASES)


def assert_agrees(scene, profile, point, strategy=MIS, seed=5):
    est = estimate_point(scene, profile, strategy, point, SAMPLES, seed)
    exact = exact_value(scene, profile, point)
    assert np.all(np.isfinite(est.value)) and np.all(np.isfinite(est.stderr)) and np.all(np.isfinite(exact))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(est.stderr > 0, (est.value - exact) / est.stderr, 0.0)
    # A zero-variance estimate (plane, axis normal) must then be exact to rounding.
    exact_when_no_noise = np.where(est.stderr > 0, True, np.isclose(est.value, exact, rtol=1e-9, atol=1e-300))
    assert np.all(np.abs(z) < Z_BOUND) and np.all(exact_when_no_noise), (est.value, est.stderr, exact)


@pytest.mark.parametrize("v", [1e-10, 1e-6, 1e-2, 1.0, 1e2, 1e4])
def test_gaussian_kernel_sizes_on_the_sphere(v):
    """From Rm = 3.5e-5 mm to Rm = 350 mm on a sphere of radius 1 mm."""
    profile = Profile(f"gaussian:v={v}", (GaussianLobe(v),), np.ones((1, 3)))
    assert_agrees(load_scene("sphere"), profile, (0.6, 0.0, 0.8))


@pytest.mark.parametrize("lobe", [CubicLobe(1e-5), CubicLobe(5.0), BurleyLobe(1e-6), BurleyLobe(0.5)],
                         ids=lambda lobe: lobe.spec)
def test_cubic_and_burley_radii_at_the_cube(lobe):
    profile = Profile(lobe.spec, (lobe,), np.ones((1, 3)))
    assert_agrees(load_scene("corner"), profile, (0.5, 0.3, 0.2))


@pytest.mark.parametrize("axis", ["normal", "mis-uniform", "mis-pbrt"])
def test_grazing_probes_at_the_terminator(axis):
    """At the terminator n.w = 0 and half the kernel lies in the dark."""
    assert_agrees(load_scene("sphere"), parse_profile("gaussian:v=0.01"), (-0.8, 0.0, 0.6),
                  Strategy(axis, "mis", "all"))


@pytest.mark.parametrize("ratio", [1e-6, 1e-3, 0.1, 1.0, 10.0])
def test_thin_slabs_from_a_millionth_of_rm(ratio):
    """Front and back crossings of a probe nearly coincide when the slab is 1e-6 Rm thick."""
    profile = parse_profile("gaussian:v=0.01")
    base = load_scene("slab").canonical
    thickness = ratio * profile.rm_max
    data = {**base, "object": {"shape": "box", "min": [-3.0, -3.0, -thickness], "max": [3.0, 3.0, 0.0]}}
    assert_agrees(parse_scene(data), profile, (0.05, 0.0, 0.0), Strategy("mis-pbrt", "mis", "all"))


@pytest.mark.parametrize("offset", [1e4, 1e6])
@pytest.mark.parametrize("scene_name, point", [("corner", (0.5, 0.1, 0.2)), ("plane", (0.05, 0.0, 0.0)),
                                               ("sphere", (-0.8, 0.0, 0.6))])
def test_large_coordinates(scene_name, point, offset):
    """The scene translated by 1e4 and 1e6 mm: float64 keeps ~1e-10 mm, far below Rm; at the
    sphere's terminator a self-shadow test would darken points with rounding-error hits."""
    shift = np.array([offset, -offset, offset])
    scene = load_scene(scene_name).translated(shift)
    assert_agrees(scene, parse_profile("gaussian:v=0.01"), np.array(point) + shift)


@pytest.mark.parametrize("lobe_mode", ["mis", "single"])
def test_weights_1e8_apart_and_empty_channels(lobe_mode):
    """A lobe 1e8 lighter than its neighbour, and a channel where one lobe has zero weight."""
    lobes = (GaussianLobe(0.001), GaussianLobe(0.05))
    weights = np.array([[1.0, 1e-8, 0.0], [1e-8, 1.0, 1.0]])
    profile = Profile("extreme-weights", lobes, weights)
    assert_agrees(load_scene("corner"), profile, (0.5, 0.4, 0.1), Strategy("mis-uniform", lobe_mode, "all"))


class _FixedUniforms:
    """Every uniform is `u`: the disk radius lands at 1 - ulp of Rm, where the chord is ~1e-8 Rm."""

    def __init__(self, u):
        self.u = u

    def random(self, shape):
        return np.full(shape, self.u)


@pytest.mark.parametrize("scene_name, point", [("plane", (0.0, 0.3, 0.0)), ("sphere", (0.6, 0.0, 0.8))])
def test_probe_segment_of_length_zero_is_finite(scene_name, point):
    """A sample whose disk radius is 1 - 2^-53 of the way to Rm gives a finite contribution."""
    from reference.estimator import sample_contributions
    from reference.surface import surface_normal
    scene, profile = load_scene(scene_name), parse_profile("gaussian:v=0.01")
    for strategy in (MIS, Strategy("normal", "single", "uniform-one"), Strategy.uniform_disk()):
        values = sample_contributions(scene, profile, strategy, np.array(point), surface_normal(scene.object, point),
                                      4, _FixedUniforms(1.0 - 2.0**-53))
        assert np.all(np.isfinite(values)), strategy.name


def test_float32_warps_against_float64():
    """The Gaussian warp evaluated in float32 (as a GPU would) stays within 2e-6 relative of
    float64 away from xi -> 1, where 1 - xi itself is not representable in float32."""
    xi = np.linspace(0.0, 1.0 - 2.0**-10, 100_001)
    lobe = GaussianLobe(0.01)
    r64 = lobe.warp(xi)
    v32, m32 = np.float32(lobe.v), np.float32(np.expm1(-lobe.rm**2 / (2 * lobe.v)))
    r32 = np.sqrt(np.float32(-2.0) * v32 * np.log1p(xi.astype(np.float32) * m32))
    rel = np.abs(r32.astype(np.float64) - r64) / np.maximum(r64, 1e-30)
    assert np.max(rel[1:]) < 2e-6
