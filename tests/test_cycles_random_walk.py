"""Cycles' RANDOM_WALK and the Mitsuba ground truth of the medium its node means (docs/cycles.md).

The remap (bssrdf_api.cycles_random_walk) against values computed by hand from the cited formulas;
the spec's errors; and one agreement test: real Cycles (16 independent renders, 1024 spp) against
volpath behind Cycles' boundary (impl_mitsuba.cycles_boundary), its paths cut at Cycles' 256 flights
(4096 spp), on the plane at 16 x 16 with its step at x = 0.5 (at x = 0, the image's middle, the mean
would not depend on the mean free path), by the harness's own bias test (metrics.job.bias_metrics
against a noisy reference: Welch t per distinct channel, Šidák) at level 1%.

False-positive rate at this size, on 24 independent pairs of seeds (`python -m tools.cycles_random_walk
seeds --seeds 24 --spp 1024 --gt-spp 1024`, docs/measured/cycles-random-walk-null.txt): 1 of 24
(p = 0.0023; the rate's 95% interval, 0.1% to 21%, holds the level; the ratios spread by 0.0052, the
standard error each states 0.0050). Power, shown by two mutations of the mapping at the same sample
sizes: the node's Color taken as the single-scattering albedo (no remap, p ~ 1e-234), and the Radius
taken as the mean free path (no 1/4 pi, p < 1e-300), each asserted p < 1e-6. Run time about 15 s.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bssrdf_api.cycles_random_walk import parse_random_walk, single_scattering_albedo
from bssrdf_api.errors import InputError
from impl_cycles import install
from impl_cycles import render as cycles
from impl_mitsuba.medium import parse_medium
from metrics.job import bias_metrics
from tests.cli import bench
from tools.cycles_checks import edited_scene
from tools.cycles_random_walk import CAPPED_DEPTH

needs_cycles = pytest.mark.skipif(install.unavailable() is not None, reason=str(install.unavailable()))
GREY = "cycles-random-walk:color=0.8,radius=1,scale=1"
CYCLES_SPP, GT_SPP = 1024, 4096


def test_the_remap_is_chiang_kutz_burley_fit_with_cycles_mean_free_path():
    """``subsurface_random_walk_remap`` at g = 0 by hand: a..f are the polynomials' constant terms
    (b and e with their exponentials at 1), alpha = (1 - A^¼) a atan(bA)^c + A^¼ d atan(eA)^f;
    sigma_t = 1 / (Radius Scale / 4 pi) / (1 - g)."""
    a, b, c = 1.8260523782, 4.98511194385 + 0.127355959438, 1.09686102424
    d, e, f = 0.496310210422, 4.23190299701 + 0.00310603949088, 2.40602999408
    for colour in (0.2, 0.5, 0.8):
        w = colour**0.25
        alpha = (1 - w) * a * math.atan(b * colour) ** c + w * d * math.atan(e * colour) ** f
        assert single_scattering_albedo(colour, 0.0) == pytest.approx(alpha, rel=1e-12)
    node = parse_random_walk("cycles-random-walk:color=0.8,radius=2:1:0.5,scale=0.5")
    sigma_t, albedo, g = node.coefficients()
    np.testing.assert_allclose(sigma_t, 4 * math.pi / np.array([1.0, 0.5, 0.25]), rtol=1e-12)
    assert albedo == pytest.approx([0.9917530252815823] * 3) and g == 0.0
    sigma_t_g, _, g = parse_random_walk("cycles-random-walk:color=0.5,radius=1,scale=1,anisotropy=0.5").coefficients()
    assert g == 0.5 and sigma_t_g[0] == pytest.approx(2 * 4 * math.pi)   # sigma_t' / (1 - g)


def test_the_node_defaults_and_cycles_clamps():
    """An input left out is the node's default (bpy 5.0.1); IOR, Roughness and Anisotropy as
    bssrdf_setup clamps them; the spec parses back to itself."""
    node = parse_random_walk("cycles-random-walk:")
    assert (node.color, node.radius, node.scale, node.ior, node.roughness, node.anisotropy) == \
        ((0.8,) * 3, (1.0, 0.2, 0.1), 0.05, 1.4, 1.0, 0.0)
    node = parse_random_walk("cycles-random-walk:ior=1,roughness=2,anisotropy=0.95")
    assert (node.ior, node.roughness, node.anisotropy) == (1.01, 1.0, 0.9)
    assert parse_random_walk(node.spec) == node
    medium = parse_medium(GREY)
    assert (medium.boundary, medium.ior, medium.roughness) == ("cycles", 1.4, 1.0)
    assert parse_medium(medium.spec).spec == medium.spec
    assert parse_medium(GREY + ",boundary=null").boundary == "null"


@pytest.mark.parametrize("spec, field", [
    ("cycles-random-walk:color=1.2", "--medium color"),
    ("cycles-random-walk:color=0.01", "--medium color"),          # alpha < 0.2: Cycles' throughput trick
    ("cycles-random-walk:radius=0:1:1", "--medium radius"),       # a diffuse channel
    ("cycles-random-walk:scale=x", "--medium scale"),
    ("cycles-random-walk:colour=0.5", "--medium"),
    ("cycles-random-walk:color=0.5,color=0.5", "--medium color"),
])
def test_a_bad_spec_is_one_input_error(spec, field):
    with pytest.raises(InputError) as info:
        parse_medium(spec)
    assert info.value.field == field and "\n" not in str(info.value)


def test_a_bad_spec_exits_2_with_one_line(tmp_path):
    for args in (("render", "--impl", "cycles", "--medium", "cycles-random-walk:radius=-1"),
                 ("render", "--impl", "embree", "--medium", GREY),
                 ("ground-truth", "--medium", GREY + ",boundary=dielectric:1.4", "--spp", "4")):
        done = bench(*args, "--scene", "plane", "--spp", "16", "--out", str(tmp_path / "x.exr"))
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert not (tmp_path / "x.exr").exists()


def _ground_truth(scene, medium):
    """volpath with paths cut as Cycles cuts its walks (at 256 flights: 0.25% of the lit plane)."""
    from impl_mitsuba.ground_truth import render_ground_truth
    return render_ground_truth(scene, medium, GT_SPP, 0, cache_dir=None, max_depth=CAPPED_DEPTH)


@pytest.fixture(scope="module")
def plane_pair():
    scene = edited_scene(edge_x=0.5)  # the step off the image's middle: its mean depends on the mean free path
    return scene, cycles.render_random_walk(scene, parse_random_walk(GREY), CYCLES_SPP, 1)


def _p(cyc, gt) -> float:
    return bias_metrics(cyc, gt.mean, cyc.mask & gt.mask, ref_var=gt.var)["bias_p_sidak"]


@needs_cycles
def test_cycles_random_walk_is_the_ground_truth_of_its_medium_on_the_plane(plane_pair):
    scene, cyc = plane_pair
    gt = _ground_truth(scene, parse_medium(GREY))
    assert (cyc.mask == gt.mask).all()
    assert _p(cyc, gt) > 0.01


@needs_cycles
@pytest.mark.parametrize("mutation", ["albedo = Color", "mean free path = Radius"])
def test_a_wrong_mapping_is_detected(plane_pair, mutation):
    scene, cyc = plane_pair
    medium = parse_medium(GREY)
    if mutation == "albedo = Color":
        medium = replace(medium, albedo=np.full(3, 0.8))
    else:
        medium = replace(medium, sigma_t=medium.sigma_t / (4 * math.pi))
    assert _p(cyc, _ground_truth(scene, medium)) < 1e-6


def test_the_cycles_boundary_refracts_in_and_is_lambertian_out():
    """impl_mitsuba.cycles_boundary as docs/cycles.md states it: from outside a refraction through the
    (here smooth) microfacet normal with weight 1 and no reflection; from inside a Lambertian lobe of
    weight 1 (eval cos/pi outwards, 0 back in)."""
    import drjit as dr
    import mitsuba as mi
    from impl_mitsuba.cycles_boundary import register
    from impl_mitsuba.variant import choose_variant

    variant, _ = choose_variant()
    mi.set_variant(variant)
    bsdf = mi.load_dict({"type": register(variant), "ior": 1.5, "alpha": 0.0})
    ctx, si = mi.BSDFContext(), dr.zeros(mi.SurfaceInteraction3f)
    s = math.sqrt(0.5)
    si.wi = mi.Vector3f(s, 0.0, s)                                          # outside, 45 degrees
    bs, weight = bsdf.sample(ctx, si, 0.5, mi.Point2f(0.3, 0.7), True)
    sin_t = s / 1.5                                                         # Snell
    np.testing.assert_allclose(np.array(bs.wo).ravel(), [-sin_t, 0.0, -math.sqrt(1 - sin_t**2)], atol=1e-3)
    np.testing.assert_allclose(np.array(weight).ravel(), 1.0)
    assert np.array(bsdf.eval(ctx, si, mi.Vector3f(0.6, 0.0, 0.8), True)).max() == 0.0   # no reflection, no NEE in
    si.wi = mi.Vector3f(0.0, 0.0, -1.0)                                     # inside
    np.testing.assert_allclose(np.array(bsdf.eval(ctx, si, mi.Vector3f(0.6, 0.0, 0.8), True)).ravel(), 0.8 / math.pi,
                               rtol=1e-6)
    assert np.array(bsdf.eval(ctx, si, mi.Vector3f(0.6, 0.0, -0.8), True)).max() == 0.0  # nothing reflected back in
    bs, weight = bsdf.sample(ctx, si, 0.5, mi.Point2f(0.3, 0.7), True)
    assert np.array(bs.wo).ravel()[2] > 0 and np.allclose(np.array(weight), 1.0)
