"""The bias test's skewness guard (metrics.bias.testable, issue 11): a skewed image-mean error is
"not testable" instead of a false alarm.

The guard's statistic is the skewness of the image-mean error under the null, from each pixel's
second and third moments about its reference value. It is checked on samples of known skewness,
and on the estimator that raised the nightly's false alarms: the uniform disk over skin's 9.6 mm
radius, whose narrowest lobe is found with probability ~1e-3, at 2 and 8 spp on 16 x 16 px.
Measured over 30 seeds each (docs/statistics.md): without the guard 43 of 60 images at 2 and 8 spp
have p < 0.01 (some below 1e-10); every one of them has a skewness above 0.2, twice the guard's
0.1. Importance-sampled images keep their test: at 256 spp the largest skewness over 135 null
configurations was 0.062.
"""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from metrics import bias
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import Strategy


def _moments(samples: np.ndarray):
    """Per-pixel mean, variance of the mean and m3 (bssrdf_api.exr) of samples (n, spp, 3)."""
    spp = samples.shape[1]
    mean = samples.mean(axis=1)
    var = samples.var(axis=1, ddof=1) / spp if spp > 1 else np.full_like(mean, np.inf)
    return mean, var, ((samples - mean[:, None]) ** 3).sum(axis=1) / float(spp) ** 3


@pytest.mark.parametrize("spp", [1, 16])
def test_error_skewness_is_that_of_the_image_mean(spp):
    """Exponential samples (skewness 2) over n pixels: the image mean's skewness is 2 / sqrt(n spp);
    the estimate's median over 200 images is within 10% of it. Measured over 40 seeds: the median
    sits 5.9% low (a ratio estimator's own bias) with a spread of 0.5%, so this fails on no seed
    (0 of 40). Power: centring each pixel at its own mean instead of the reference (the delta terms
    dropped) reads 0 at 1 spp; m3 scaled by spp^2 instead of spp^3 reads 16x too high at 16 spp."""
    rng = np.random.default_rng(spp)
    n, mask = 4096 // spp, np.ones(4096 // spp, bool)
    estimates = []
    for _ in range(200):
        mean, var, m3 = _moments(rng.exponential(size=(n, spp, 3)))
        estimates.append(bias.error_skewness(mean, var, m3, np.ones((n, 3)), mask, spp))
    assert np.median(estimates) == pytest.approx(2 / np.sqrt(n * spp), rel=0.1)


def _uniform_disk_p_values(spp: int, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """p-value with the guard and without it (NaN: not tested) of uniform-disk renders over skin."""
    scene = load_scene("plane").with_resolution([16, 16])
    profile, strategy = parse_profile("skin"), Strategy.parse("uniform-disk")
    ref, _ = exact_image(scene, profile)
    guarded, unguarded = [], []
    for seed in seeds:
        r = render(scene, profile, strategy, spp, seed, threads=1)
        err = bias.image_error(r.mean, r.var, ref, r.mask, spp, None, r.batches, r.cov, r.m3)
        guarded.append(bias.p_value(err))
        err.skewness = 0.0  # the mutation: the guard removed
        unguarded.append(bias.p_value(err))
    return np.array(guarded), np.array(unguarded)


@pytest.mark.parametrize("spp", [2, 8])
def test_uniform_disk_over_skin_raises_no_alarm(spp):
    """Over 20 seeds, no image is flagged (p < 0.01) with the guard; without it at least 8 are
    (measured 26/30 at 2 spp and 17/30 at 8 spp: the defect the guard removes)."""
    guarded, unguarded = _uniform_disk_p_values(spp, range(20))
    assert not np.any(guarded < 0.01)
    assert np.sum(unguarded < 0.01) >= 8


@pytest.mark.parametrize("scene, profile, spp", [("sphere", "gaussian:v=0.01", 16), ("corner", "skin", 256),
                                                 ("slab-thin", "skin", 256)])
def test_importance_sampled_images_stay_testable(scene, profile, spp):
    """Axis and weight MIS keep their test: skewness below half the guard's level on 5 seeds."""
    s = load_scene(scene).with_resolution([16, 16])
    p = parse_profile(profile)
    ref, _ = exact_image(s, p)
    for seed in range(5):
        r = render(s, p, Strategy.parse("mis-uniform/mis/all"), spp, seed, threads=1)
        err = bias.image_error(r.mean, r.var, ref, r.mask, spp, None, r.batches, r.cov, r.m3)
        assert err.skewness < bias.SKEWNESS_MAX / 2 and bias.testable(err)
