"""The per-pixel data of API 1.1 and 1.2: the batch rule, the renders' batch means and third moments,
and their EXR layout."""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.batches import BATCHES, batch_counts, batch_means, batch_of
from bssrdf_api.exr import read_exr, split_batches, split_covariance, split_tail, split_third_moment, write_exr
from bssrdf_api.scene import load_scene
from bssrdf_api.tail import keep_largest
from impl_numpy.moments import Moments, PixelMoments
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
    np.testing.assert_allclose(split_third_moment(channels), result.m3, rtol=1e-6, atol=1e-30)


def test_third_moment_merged_batch_by_batch_is_that_of_all_samples():
    """`Moments` merged over unequal batches gives the M3 of the pooled samples (Pébay 2008 eq. 2.1) to
    rounding, on skewed samples far from 0 (where raw power sums would cancel)."""
    rng = np.random.default_rng(3)
    samples = 1e3 + rng.exponential(size=(4, 700, 3)) ** 2
    moments = Moments(4)
    for lo, hi in ((0, 1), (1, 5), (5, 300), (300, 700)):
        moments.add(samples[:, lo:hi])
    dev = samples - samples.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(moments.m3, (dev**3).sum(axis=1), rtol=1e-9)
    np.testing.assert_allclose(moments.third_moment_of_mean(), (dev**3).sum(axis=1) / 700**3, rtol=1e-9)


@pytest.mark.parametrize("spp", [1, 5, 16, 100])
def test_pixel_moments_kernel_is_the_numpy_definition(spp):
    """The fused kernel of `PixelMoments.add` gives `Moments`' mean, M2, M3 and cross M2, the batch means
    of `bssrdf_api.batches.batch_means` and the largest samples of `keep_largest`, over uneven adds."""
    rng = np.random.default_rng(spp)
    values, pixel = rng.exponential(size=(37, spp, 3)) ** 2, np.arange(37) + 11
    fused, plain = PixelMoments(pixel, spp), Moments(37)
    cuts = sorted({0, spp, *rng.integers(0, spp, 3).tolist()})
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        fused.add(values[:, lo:hi])
        plain.add(values[:, lo:hi])
    for name in ("mean", "m2", "m3", "cross"):
        np.testing.assert_allclose(getattr(fused, name), getattr(plain, name), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fused.batch_means(), batch_means(values, pixel, spp), rtol=1e-12)
    assert np.array_equal(np.sort(fused.largest, axis=1), np.sort(keep_largest(None, values.sum(axis=2)), axis=1))
