"""The Mitsuba scene matches the scene's camera pixel for pixel, and the half-space box is big enough."""


import numpy as np
from scipy import stats

from impl_mitsuba.ground_truth import render_ground_truth, render_passes
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.scene_dict import build_scene_dict
from impl_mitsuba.variant import choose_variant
from bssrdf_api.camera import orthographic_rays
from bssrdf_api.scene import load_scene, parse_scene

MARKER = np.array([0.5, 0.3, 0.0])


def _marker_scene():
    """A small sphere off-centre, a tilted 'up' and a non-square image: any flip or swap moves the blob."""
    return parse_scene({
        "name": "marker",
        "object": {"shape": "sphere", "center": MARKER.tolist(), "radius": 0.15},
        "lights": [{"type": "directional", "direction": [0.0, 0.0, 1.0], "irradiance": [1.0, 1.0, 1.0]}],
        "camera": {"type": "orthographic", "origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0],
                   "up": [0.4, 1.0, 0.0], "width": 2.0, "resolution": [20, 14]},
    })


def _expected_pixel(scene):
    origins, _ = orthographic_rays(scene.camera)
    dist = np.linalg.norm(origins[..., :2] - MARKER[:2], axis=-1)
    return np.array(np.unravel_index(np.argmin(dist), dist.shape), dtype=float)


def _centroid(weight):
    i, j = np.indices(weight.shape)
    return np.array([(i * weight).sum(), (j * weight).sum()]) / weight.sum()


def test_marker_lands_in_the_same_pixel_in_mitsubas_sensor_and_in_the_ground_truth():
    """The blob's centroid is within 0.5 px of the pixel whose centre ray passes nearest the marker.

    Deterministic up to Monte Carlo noise in the blob's brightness (it is lit
    along the view, so the blob is symmetric). Catches a mirrored or transposed
    sensor, a wrong extent or aspect, or a wrong `up`.
    """
    import mitsuba as mi
    choose_variant()
    scene, medium = _marker_scene(), parse_medium("sigma_t=10,albedo=0.9")
    expected = _expected_pixel(scene)
    image = np.array(mi.render(mi.load_dict(build_scene_dict(scene, medium)), spp=32))
    assert image.shape[:2] == (14, 20)
    np.testing.assert_allclose(_centroid(image.mean(axis=-1)), expected, atol=0.5)
    result = render_ground_truth(scene, medium, 8, 0, cache_dir=None)
    np.testing.assert_allclose(_centroid(result.mask.astype(float)), expected, atol=0.5)
    np.testing.assert_allclose(_centroid(result.mean.mean(axis=-1)), expected, atol=0.5)


def test_doubling_the_halfspace_box_changes_the_plane_less_than_its_noise():
    """Plane scene, margin and depth x1 and x2: sum of z^2 of the pixel differences below chi^2(n) 0.999 quantile.

    Independent seeds, so under "the box is big enough" the statistic is chi^2
    with n = pixels of non-zero variance; false-positive rate 1e-3. Catches a
    margin too small for the medium's lateral or depth transport.
    """
    scene, medium = load_scene("plane").with_resolution((32, 2)), parse_medium("sigma_t=20,albedo=0.99")
    variant, _ = choose_variant()
    a = render_passes(scene, medium, 512, 1, variant, margin_scale=1.0, strip="off")
    b = render_passes(scene, medium, 512, 2, variant, margin_scale=2.0, strip="off")
    var = (a.var + b.var)[..., 0]  # a grey medium: the three channels are the same samples
    used = var > 0
    chi2 = float((((a.mean - b.mean)[..., 0] ** 2)[used] / var[used]).sum())
    assert chi2 < stats.chi2.ppf(0.999, used.sum()), (chi2, used.sum())
