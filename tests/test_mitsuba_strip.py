"""The plane's ground truth as one repeated row: when it applies, that it is the full image, and its variance."""

import json
import math

import numpy as np

from bssrdf_api.scene import load_scene, parse_scene
from impl_mitsuba.ground_truth import render_ground_truth, render_passes
from impl_mitsuba.halfspace import halfspace_box
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.strip import broadcast, invariant_rows, marginal
from impl_mitsuba.variant import choose_variant
from metrics.sidak import sidak_z

MEDIUM = parse_medium("sigma_t=20,albedo=0.99")
FAST = parse_medium("sigma_t=20,albedo=0.9")  # paths 10x shorter: the strip test in a few seconds


def _plane(resolution=(32, 32), up=(0.0, 1.0, 0.0), occluder=None):
    data = json.loads(json.dumps(load_scene("plane").with_resolution(resolution).canonical))
    data["camera"]["up"] = list(up)
    if occluder is not None:
        data["occluders"][0]["corners"] = occluder
    return parse_scene(data)


def _invariant(scene):
    lo, hi, _ = halfspace_box(scene, MEDIUM)
    return invariant_rows(scene, lo, hi)


def test_only_scenes_that_do_not_change_along_the_rows_are_strips():
    """The plane is; a camera turned by 45 degrees, an occluder turned by 1 degree, or a sphere are not."""
    assert _invariant(_plane())
    assert not _invariant(_plane(up=(1.0, 1.0, 0.0)))
    c, s = math.cos(math.radians(1.0)), math.sin(math.radians(1.0))
    corners = [[-100.0, -100.0], [0.0, -100.0], [0.0, 100.0], [-100.0, 100.0]]
    turned = [[c * x - s * y, s * x + c * y, 2.0] for x, y in corners]
    assert not _invariant(_plane(occluder=turned))
    assert not invariant_rows(load_scene("sphere"), np.zeros(3), np.zeros(3))


def test_broadcast_variance_makes_the_image_mean_exact():
    """sum(var_eff) / (H W)^2 equals the true variance of the image mean, sum(var_row) / W^2 (deterministic)."""
    rng = np.random.default_rng(0)
    row_var = rng.uniform(0.1, 1.0, (16, 3))
    _, var = broadcast(rng.normal(size=(16, 3)), row_var, 24)
    np.testing.assert_allclose(var.sum(axis=(0, 1)) / (24 * 16) ** 2, row_var.sum(axis=0) / 16**2, rtol=1e-12)


def test_strip_equals_the_full_image_within_noise():
    """The strip's row against the column means of the full render (independent seeds), Šidák over columns.

    Columns whose strip pixel has at least 100 effective samples (mean^2 / var,
    as `metrics.job.t_testable`; deep in the shadow a pixel's 256 samples
    are a few rare hits) are compared, each z near normal; family-wise rate 1e-3.
    Catches a strip from the wrong rays (another row's x, a shifted column) or
    the wrong variance (a missing factor of the rows sharing samples).
    """
    variant, _ = choose_variant()
    if variant.startswith("scalar"):
        import pytest
        pytest.skip(f"{variant}: too slow for 32^2 px")
    scene = _plane()
    strip = render_passes(scene, FAST, 256, 1, variant)
    full = render_passes(scene, FAST, 256, 2, variant, strip="off")
    row, row_var, shared = marginal(strip)
    assert shared == 32 and np.all(strip.mean == row)
    np.testing.assert_array_equal(strip.mask, full.mask)
    column_var = full.var[..., 0].sum(axis=0) / 32**2
    total = row_var[0, :, 0] + column_var
    used = (row_var[0, :, 0] > 0) & (row[0, :, 0] ** 2 >= 100 * row_var[0, :, 0])
    z = np.abs(row[0, used, 0] - full.mean[..., 0].mean(axis=0)[used]) / np.sqrt(total[used])
    assert z.max() < sidak_z(1e-3, int(used.sum())), z.max()


def test_strip_metadata_survives_the_cache(tmp_path):
    """A cached strip comes back with its row and rows sharing samples, so comparisons still know it."""
    scene = _plane((16, 8))
    first = render_ground_truth(scene, MEDIUM, 4, 0, cache_dir=tmp_path)
    again = render_ground_truth(scene, MEDIUM, 4, 0, cache_dir=tmp_path)
    assert (first.extra["cache"], again.extra["cache"]) == ("miss", "hit")
    assert again.extra["strip"] == first.extra["strip"] and first.extra["strip"]["rows_sharing_samples"] == 8
    np.testing.assert_array_equal(marginal(again)[1], marginal(first)[1])
