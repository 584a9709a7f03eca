"""The per-pixel data of API 1.1: the batch rule, the renders' batch means and their EXR layout."""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.batches import BATCHES, batch_counts, batch_of
from bssrdf_api.exr import read_exr, split_batches, split_covariance, split_tail, write_exr
from bssrdf_api.scene import load_scene
from impl_numpy.render import render as embree_render
from reference.profile import parse_profile
from reference.render import render as reference_render
from reference.strategy import Strategy


@pytest.mark.parametrize("spp", [1, 3, 16, 20, 100, 1024])
def test_counts_follow_the_rule(spp):
    """`batch_counts` is the histogram of `batch_of` over a pixel's samples, and they add up to spp."""
    for pixel in range(7):
        rule = np.bincount(batch_of(np.full(spp, pixel), np.arange(spp), spp), minlength=BATCHES)
        assert np.array_equal(batch_counts(np.array(pixel), spp), rule) and rule.sum() == spp


@pytest.mark.parametrize("render", [embree_render, reference_render], ids=["embree", "reference"])
@pytest.mark.parametrize("spp", [5, 64])
def test_batch_means_average_to_the_mean_and_survive_the_exr(tmp_path, render, spp):
    """The count-weighted batch means are the pixel mean (to rounding), the channel covariance is a
    covariance (|cov| <= sqrt(var var)), and the EXR gives batches, covariance and tail back."""
    scene = load_scene("sphere").with_resolution([8, 8])
    result = render(scene, parse_profile("skin"), Strategy.parse("mis-uniform/mis/all"), spp, 0)
    counts = batch_counts(np.arange(64).reshape(8, 8), spp)[..., None]
    np.testing.assert_allclose((result.batches * counts).sum(axis=2) / spp, result.mean, rtol=1e-12, atol=1e-15)
    pairs = [(0, 1), (0, 2), (1, 2)]
    bound = np.stack([np.sqrt(result.var[..., i] * result.var[..., j]) for i, j in pairs], axis=-1)
    assert np.all(np.abs(result.cov) <= bound * (1 + 1e-9) + 1e-300)
    write_exr(tmp_path / "x.exr", result.channels(), result.metadata())
    channels, meta = read_exr(tmp_path / "x.exr")
    np.testing.assert_allclose(split_batches(channels), result.batches, rtol=1e-6, atol=1e-30)
    np.testing.assert_allclose(split_covariance(channels), result.cov, rtol=1e-6, atol=1e-30)
    np.testing.assert_array_equal(split_tail(meta)["tail"], result.tail)
