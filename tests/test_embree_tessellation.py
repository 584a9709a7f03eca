"""Meshes sized from the profile and the scene, and the bias they cause (impl_numpy/tessellation.py)."""

from __future__ import annotations

import numpy as np
import pytest

from impl_numpy.context import build_context
from impl_numpy.tessellation import (CHORD_TOLERANCE_RADIUS, CHORD_TOLERANCE_RM, box_mesh, chord_tolerance,
                                     geodesic_sphere_mesh, sphere_mesh)
from tools.tessellation_bias import measure
from reference.profile import parse_profile
from reference.strategy import Strategy
from bssrdf_api.scene import Sphere, load_scene


def _max_gap_sampled(mesh, sphere, samples=200_000, seed=1):
    """Largest distance from points of the facets to the sphere, sampled (checks the analytic bound)."""
    rng = np.random.default_rng(seed)
    face = rng.integers(len(mesh.faces), size=samples)
    bary = rng.dirichlet(np.ones(3), size=samples)
    points = np.einsum("ik,ikd->id", bary, mesh.vertices[mesh.faces[face]])
    return float(np.max(sphere.radius - np.linalg.norm(points - sphere.center, axis=1)))


def _bend(mesh) -> np.ndarray:
    """Per edge and side: the height of the far vertex of one face over the plane of the other
    (every edge is shared by two faces; a mesh bending outwards at every edge is convex)."""
    f = mesh.faces
    edges, far = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), np.concatenate([f[:, 2], f[:, 0], f[:, 1]])
    face, key = np.tile(np.arange(len(f)), 3), np.sort(edges, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, face, far = key[order], face[order], far[order]
    one, other = slice(0, None, 2), slice(1, None, 2)
    assert np.array_equal(key[one], key[other])  # closed: each edge in exactly two faces
    v = mesh.vertices
    return np.concatenate([np.einsum("ij,ij->i", mesh.normals[face[a]], v[far[b]] - v[key[a][:, 0]])
                           for a, b in ((one, other), (other, one))])


def test_object_meshes_are_convex():
    """What lets a shadow ray skip the object (impl_numpy/context.py): every edge of the geodesic
    sphere bends outwards (by 1.7e-5 R at the default scene's 297 680 triangles), a box's are flat
    or bend outwards."""
    for n in (1, 3, 40, 122):
        sphere = Sphere(np.array([0.3, -1.0, 2.0]), 2.0)
        assert _bend(geodesic_sphere_mesh(sphere, n)).max() < -1e-6 * sphere.radius, n
    assert _bend(box_mesh(np.array([-1.0, -2.0, 0.0]), np.array([1.0, 0.5, 3.0]))).max() <= 1e-15


def test_sphere_chord_error_is_bounded_by_the_radius_and_the_smallest_lobe():
    for radius, profile in ((1.0, "skin"), (0.5, "gaussian:v=0.0001"), (3.0, "burley:d=0.02")):
        sphere, rm = Sphere(np.array([1.0, 2.0, -3.0]), radius), parse_profile(profile).rm.min()
        mesh = sphere_mesh(sphere, chord_tolerance(radius, rm))
        assert mesh.chord_error <= min(CHORD_TOLERANCE_RADIUS * radius, CHORD_TOLERANCE_RM * rm)
        assert _max_gap_sampled(mesh, sphere) <= mesh.chord_error * (1 + 1e-9)


def test_halfspace_box_is_just_large_enough_for_the_profile_and_the_view():
    """Top face = the plane over the shading points grown by Rm_max; Rm_max deep; no larger."""
    scene, profile = load_scene("plane"), parse_profile("skin")
    lo, hi = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0])
    v = build_context(scene, profile, lo, hi).mesh.vertices
    reach = profile.rm_max
    assert np.all(v.min(axis=0)[:2] <= lo[:2] - reach) and np.all(v.max(axis=0)[:2] >= hi[:2] + reach)
    assert v.max(axis=0)[2] == 0.0 and -v.min(axis=0)[2] >= reach
    assert np.all(v.max(axis=0) - v.min(axis=0) <= np.array([2.0, 2.0, 0.0]) + 2.2 * reach)


def test_tessellation_bias_is_far_below_the_statistical_resolution():
    """Bias measured against the exact value on a coarse mesh (n = 8, resolved), scaled to the default mesh.

    The bias is O(chord error); at n = 8 it is -3e-3, measured to +-1e-4. Its
    ratio to the chord error times the default chord error (~2e-5) must stay
    below 1e-4 relative, 10x under the finest resolution of the suites (1e-3),
    with 4 standard errors of margin (false-positive rate ~3e-5).
    """
    scene, profile = load_scene("sphere"), parse_profile("gaussian:v=0.01")
    point = np.array([0.6, 0.0, 0.8])
    row = measure(scene, profile, Strategy("normal", "single", "uniform-one"), point, (8,), 1 << 18, seed=4)[0]
    default = sphere_mesh(scene.object, chord_tolerance(1.0, profile.rm.min())).chord_error
    slope = abs(row["relative_bias"]) + 4 * row["relative_stderr"]
    assert slope / row["chord_error"] * default < 1e-4
    assert row["relative_bias"] < 0 < -row["relative_bias"] - 4 * row["relative_stderr"]  # resolved at n = 8
    assert geodesic_sphere_mesh(scene.object, 8).chord_error == row["chord_error"]


def test_a_kernel_finer_than_the_finest_sphere_mesh_is_refused():
    """Rm = 3.5e-5 mm asks for a chord error of 3.5e-8 mm, beyond the 3.2M-triangle limit: the
    embree implementation refuses with the limit in the message instead of returning the
    facets' answer (at v = 1e-14 the estimate was silently 0 before this check)."""
    from impl_numpy.render import estimate_point
    from bssrdf_api.errors import InputError

    with pytest.raises(InputError, match="chord error"):
        estimate_point(load_scene("sphere"), parse_profile("gaussian:v=1e-10"), Strategy(), (0.6, 0.0, 0.8), 64, 0)


def test_burley_on_a_tessellated_sphere_carries_a_warning():
    """Burley's cusp sees the facets to first order (chord error / d): the result says so;
    a Gaussian of the same scale, which sees them to second order, does not."""
    from impl_numpy.render import estimate_point

    burley = estimate_point(load_scene("sphere"), parse_profile("burley:d=0.02"), Strategy(), (0.6, 0.0, 0.8), 64, 0)
    gaussian = estimate_point(load_scene("sphere"), parse_profile("gaussian:v=0.01"), Strategy(), (0.6, 0.0, 0.8), 64, 0)
    assert any("Burley" in w for w in burley.warnings) and not gaussian.warnings
