"""No path lost on an edge: the ground truth against Chandrasekhar's exact half-space, on the box's
face diagonals and edges, and the plane's invariance along its shadow edge.

The defect these catch (issue 12): Mitsuba's ``cube`` is two triangles per
face, and a ray exactly through the edge two triangles share can miss both;
the `two_triangle_faces` fixture puts that box back (the mutation that shows
each test's power at the sample size it runs with).
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_api.scene import load_scene, parse_scene
from impl_mitsuba import scene_dict
from impl_mitsuba.chandrasekhar import h_moment, normal_reflection
from impl_mitsuba.ground_truth import render_passes
from impl_mitsuba.halfspace import halfspace_box
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.variant import choose_variant
from metrics.sidak import sidak_z

FAMILY_RATE = 1e-3  # false-positive rate of each test's family of comparisons (Šidák)


@pytest.fixture
def two_triangle_faces(monkeypatch):
    """The box as Mitsuba's ``cube`` (two triangles per face): the defect of issue 12."""
    import mitsuba as mi

    def cube(scene, medium, margin_scale=1.0):
        obj = scene.object
        lo, hi = (obj.min, obj.max) if hasattr(obj, "min") else halfspace_box(scene, medium, margin_scale)[:2]
        m = np.diag([*(0.5 * (hi - lo)), 1.0])
        m[:3, 3] = 0.5 * (lo + hi)
        return {"type": "cube", "to_world": mi.ScalarTransform4f(m.tolist()),
                "bsdf": scene_dict.boundary_dict(medium), "interior": scene_dict.medium_dict(medium)}

    monkeypatch.setattr(scene_dict, "object_dict", cube)


def _render(scene, medium, spp, seed):
    """Every pixel traced (no strip: the uniform half-space would otherwise be one row, repeated)."""
    variant, _ = choose_variant()
    if variant.startswith("scalar") and spp * scene.camera.resolution[0] * scene.camera.resolution[1] > 1 << 14:
        pytest.skip(f"{variant}: one Python call per sample is too slow for {spp} spp here")
    return render_passes(scene, medium, spp, seed, variant, strip="off")


def test_h_function_has_its_exact_zeroth_moment():
    """int_0^1 H = (2 / alpha)(1 - sqrt(1 - alpha)) (Chandrasekhar 1960, Ch. V) to 1e-12: a wrong kernel fails."""
    for alpha in (0.3, 0.9, 0.99, 0.999):
        assert h_moment(alpha) == pytest.approx(2 / alpha * (1 - math.sqrt(1 - alpha)), rel=1e-12)


def _halfspace(width=1.2, resolution=15):
    """Light and orthographic camera straight down; the box is centred on the view, so with this width
    and an odd resolution pixel centres lie exactly on both diagonals of its top face and on their
    crossing (with two-triangle faces 2, 10 and 2 camera rays enter through the back face at
    albedo 0.3, 0.9, 0.99)."""
    return parse_scene({
        "name": "uniform-halfspace", "object": {"shape": "halfspace", "center": [0.0, 0.0, 0.0]},
        "lights": [{"type": "directional", "direction": [0.0, 0.0, 1.0], "irradiance": [1.0, 1.0, 1.0]}],
        "camera": {"type": "orthographic", "origin": [0.0, 0.0, 1.0], "target": [0.0, 0.0, 0.0],
                   "up": [0.0, 1.0, 0.0], "width": width, "resolution": [resolution, resolution]}})


def chandrasekhar_z(albedo, spp=256, seed=0):
    """Largest |z| over the pixels and |z| of the image mean, against L/E = alpha H(1)^2 / (8 pi).

    The pixel value is volpath's outgoing radiance with no factor applied, and
    it is what Chandrasekhar's law gives: SPEC §1's "L/pi" is this radiance
    (a BSSRDF's L is pi times it). Grey medium: channel R. Every pixel has the
    same true variance (the half-space is uniform), so each pixel's z uses the
    image's pooled variance of the mean: a pixel's own estimate at 256 skewed
    samples falls with its mean, which would make low pixels look extreme.
    """
    result = _render(_halfspace(), parse_medium(f"sigma_t=10,albedo={albedo}"), spp, seed)
    exact = normal_reflection(albedo)
    mean, var = result.mean[..., 0], result.var[..., 0]
    assert result.mask.all()
    z = np.abs(mean - exact) / math.sqrt(var.mean())
    z_mean = abs(mean.mean() - exact) / (math.sqrt(var.sum()) / mean.size)
    return float(z.max()), float(z_mean), mean.size


@pytest.mark.parametrize("albedo", [0.3, 0.9, 0.99])
def test_uniform_halfspace_matches_chandrasekhar_in_every_pixel(albedo):
    """Every pixel within the Šidák z bound over the 225 pixels, and the image mean within its interval.

    Each family has false-positive rate 1e-3 (normal approximation of 256-sample
    means; the p-values measured uniform on 50 seeds at albedo 0.3 and 0.9, 30 at 0.99:
    `python -m tests.mitsuba_edges_rates`, docs/mitsuba.md).
    Power: `test_two_triangle_faces_are_caught` (the box's truncation costs
    ~4e-4 of the value, below the image mean's 3e-3 relative standard error).
    """
    z_pixel, z_mean, n = chandrasekhar_z(albedo)
    assert z_pixel < sidak_z(FAMILY_RATE, n), z_pixel
    assert z_mean < sidak_z(FAMILY_RATE, 1), z_mean


@pytest.mark.parametrize("albedo", [0.3, 0.9, 0.99])
def test_two_triangle_faces_are_caught(two_triangle_faces, albedo):
    """The mutation: with Mitsuba's two-triangle ``cube`` the same check fails at every albedo."""
    z_pixel, _, n = chandrasekhar_z(albedo)
    assert z_pixel > sidak_z(FAMILY_RATE, n), z_pixel


def _cube_on_its_corner(shift=0.0):
    """A cube seen along its diagonal and lit along the view (the shadow rays retrace the camera rays).

    The vertical edge x = y = 0.5 and the corner (0.5, 0.5, 0.5) project onto
    the centre column, so with an odd resolution pixel centres lie exactly on
    that edge and on the corner; `shift` moves the camera sideways (along
    `right`) by that fraction of a pixel.
    """
    d = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    right = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)  # normalize(view x up), view = -d, up = z
    width, resolution = 2.0, 21
    offset = shift * width / resolution * right
    return parse_scene({
        "name": "cube-edge", "object": {"shape": "box", "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
        "lights": [{"type": "directional", "direction": d.tolist(), "irradiance": [1.0, 1.0, 1.0]}],
        "camera": {"type": "orthographic", "origin": (3.0 * d + offset).tolist(), "target": offset.tolist(),
                   "up": [0.0, 0.0, 1.0], "width": width, "resolution": [resolution, resolution]}})


def edge_column_z(spp=256, seed=1):
    """Largest |z| between the centre column on the cube's edge and 1e-4 px beside it (independent seeds).

    The radiance leaving a convex edge towards the camera is continuous from
    the faces that meet there, so the two columns agree up to ~1e-4 px / mean
    free path (1e-5 relative here), far below their noise.
    """
    medium = parse_medium("sigma_t=10,albedo=0.9")
    on = _render(_cube_on_its_corner(), medium, spp, seed)
    beside = _render(_cube_on_its_corner(1e-4), medium, spp, seed + 1_000_000)
    column = on.mean.shape[1] // 2
    seen = on.mask[:, column] & beside.mask[:, column]
    a, b = on.mean[seen, column, 0], beside.mean[seen, column, 0]
    var = on.var[seen, column, 0] + beside.var[seen, column, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.abs(a - b) / np.sqrt(var)
    return float(np.max(np.nan_to_num(z, nan=np.inf))), int(seen.sum())


def test_pixels_on_the_cube_edge_keep_their_paths():
    """The edge's pixels equal their neighbours 1e-4 px away within the Šidák bound (rate 1e-3)."""
    z, n = edge_column_z()
    assert n >= 8 and z < sidak_z(FAMILY_RATE, n), (z, n)


def test_two_triangle_faces_lose_paths_on_the_cube_edge(two_triangle_faces):
    z, n = edge_column_z()
    assert z > sidak_z(FAMILY_RATE, n), (z, n)


def plane_row_chi2(spp=256, seed=0):
    """Chi^2 of the built-in plane's pixels about their column means, and its degrees of freedom.

    The built-in plane (64 x 64 px) with ``sigma_t=20,albedo=0.9``, rendered in
    full (no strip). The scene does not change along y, so the H rows of a
    column are independent estimates of one value; with the column's pooled
    variance of the mean v (the average over its rows, stable where one
    pixel's is not), ``(x_ij - mean_j)^2 / (v_j (1 - 1/H))`` sums to chi^2 with
    ``(H - 1)`` degrees of freedom per column.
    """
    variant, _ = choose_variant()
    if variant.startswith("scalar"):
        pytest.skip(f"{variant}: too slow for 64^2 px at {spp} spp")
    result = render_passes(load_scene("plane"), parse_medium("sigma_t=20,albedo=0.9"), spp, seed, variant,
                           strip="off")
    mean, var = result.mean[..., 0], result.var[..., 0]
    rows = mean.shape[0]
    pooled = var.mean(axis=0)
    used = pooled > 0
    z2 = (mean[:, used] - mean[:, used].mean(axis=0)) ** 2 / (pooled[used] * (1 - 1 / rows))
    return float(z2.sum()), int(used.sum()) * (rows - 1)


def test_plane_is_invariant_along_its_shadow_edge():
    """Chi^2 below its 1 - 1e-3 quantile: what the strip (`impl_mitsuba.strip`) relies on.

    Rate 1e-3 (measured on 50 seeds: docs/mitsuba.md). Power: with two-triangle
    faces the pixels on the diagonal lose their paths and chi^2 is 1.9 x its
    degrees of freedom (`test_two_triangle_faces_darken_the_plane_diagonal`).
    """
    chi2, dof = plane_row_chi2()
    assert dof > 0 and chi2 < stats.chi2.isf(FAMILY_RATE, dof), (chi2, dof)


def test_two_triangle_faces_darken_the_plane_diagonal(two_triangle_faces):
    chi2, dof = plane_row_chi2()
    assert chi2 > stats.chi2.isf(FAMILY_RATE, dof), (chi2, dof)
