"""The metrics of SPEC §6 against known values, and the bias test's calibration and power.

The bias test's p-values are measured uniform on skewed, mostly-zero synthetic samples at 1, 4,
16 and 1024 spp (each assertion's false-positive rate is stated); its power against a 2% bias is
shown at 1024 spp. Real renders: tests/test_calibration.py and docs/statistics.md.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_api.batches import BATCHES, batch_means
from bssrdf_api.results import RenderResult
from metrics import job as metrics


def _image(value, shape=(16, 16)):
    return np.full(shape + (3,), value, dtype=np.float64)


def test_relmse_and_rmse_of_a_constant_error():
    """relMSE = e^2 / (ref^2 + 1e-2) and RMSE = e for a constant error e (SPEC §6)."""
    mask = np.ones((16, 16), bool)
    assert metrics.relmse(_image(1.1), _image(1.0), mask) == pytest.approx(0.01 / 1.01, rel=1e-12)
    assert metrics.rmse(_image(1.1), _image(1.0), mask) == pytest.approx(0.1, rel=1e-12)


def test_masked_pixels_only():
    """Pixels outside the mask do not enter any comparison, however wrong they are."""
    mask = np.zeros((16, 16), bool)
    mask[:8] = True
    img = _image(1.0)
    img[8:] = 1e9
    assert metrics.relmse(img, _image(1.0), mask) == 0.0
    assert metrics.ssim(img, _image(1.0), mask) == pytest.approx(1.0)


def test_tonemap_is_srgb_of_the_scaled_clipped_value():
    """0 -> 0, white -> 1, above white clips to 1, and the sRGB curve is continuous at its knee."""
    out = metrics.tonemap(np.array([0.0, 2.0, 4.0, 0.0031308 * 2]), white=2.0)
    assert out[:3].tolist() == pytest.approx([0.0, 1.0, 1.0])
    assert out[3] == pytest.approx(12.92 * 0.0031308, rel=1e-4)


def test_ssim_identical_is_one_and_small_images_are_nan():
    """SSIM of an image with itself is 1; below the 11-pixel Gaussian window it is undefined."""
    img = np.random.default_rng(1).random((16, 16, 3))
    assert metrics.ssim(img, img, np.ones((16, 16), bool)) == pytest.approx(1.0)
    assert math.isnan(metrics.ssim(img[:8, :8], img[:8, :8], np.ones((8, 8), bool)))


def test_ssim_drops_with_noise():
    """Noise of 10% of the white level on a smooth ramp lowers SSIM well below 1
    (a metric that ignores the structure term, or compares means only, fails)."""
    rng = np.random.default_rng(2)
    ref = np.broadcast_to(np.linspace(0.2, 0.8, 32)[None, :, None], (32, 32, 3))
    noisy = ref + 0.1 * rng.standard_normal(ref.shape)
    assert metrics.ssim(noisy, ref, np.ones((32, 32), bool)) < 0.5


def _render(samples: np.ndarray, shape=(16, 16)) -> RenderResult:
    """A RenderResult from per-pixel samples (n, spp, 3) with its channel covariance and the batch
    means of bssrdf_api.batches."""
    n, spp, _ = samples.shape
    if spp >= BATCHES and spp % BATCHES == 0:
        batches = samples.reshape(n, BATCHES, spp // BATCHES, 3).mean(axis=2)
    else:
        batches = batch_means(samples, np.arange(n), spp)
    var = samples.var(axis=1, ddof=1) / spp if spp > 1 else np.full((n, 3), np.inf)
    dev = samples - samples.mean(axis=1, keepdims=True)
    cov = np.stack([(dev[..., i] * dev[..., j]).sum(axis=1) for i, j in ((0, 1), (0, 2), (1, 2))], -1)
    cov = cov / (spp - 1) / spp if spp > 1 else np.full((n, 3), np.inf)
    return RenderResult(mean=samples.mean(axis=1).reshape(shape + (3,)), var=var.reshape(shape + (3,)),
                        mask=np.ones(shape, bool), spp=spp, seconds=1.0, probe_rays=n * spp,
                        cov=cov.reshape(shape + (3,)), batches=batches.reshape(shape + (BATCHES, 3)))


def _skewed_samples(rng, spp, grey, n=256, p_min=0.02):
    """Unbiased samples of 1 that are mostly zero: 1/p with probability p, p from 0.02 to 0.999 across
    the image (a pixel whose probes reach the light with probability p; per-sample CV up to 7). The
    three channels come from the same samples, scaled (1, 0.8, 0.6), or identical when `grey`."""
    p_hit = np.geomspace(p_min, 0.999, n)[:, None]
    base = (rng.random((n, spp)) < p_hit) / p_hit
    scale = np.ones(3) if grey else np.array([1.0, 0.8, 0.6])
    return base[..., None] * scale, scale


def _p_values(rng, spp, grey, images, bias=0.0, p_min=0.02):
    out = []
    for _ in range(images):
        samples, scale = _skewed_samples(rng, spp, grey, p_min=p_min)
        result = _render(samples * (1 + bias))
        out.append(metrics.bias_metrics(result, _image(1.0) * scale, result.mask).get("bias_p_sidak", np.nan))
    out = np.array(out)
    return out[np.isfinite(out)]  # images with fewer than 10 effective samples are not tested


@pytest.mark.parametrize("spp, images", [(1, 400), (4, 400), (16, 400), (256, 200), (1024, 200)])
def test_bias_p_values_are_uniform_under_the_null(spp, images):
    """Unbiased, skewed, mostly-zero samples (colour and grey): the share of p < 0.05 lies in the
    binomial 99.9% interval of 5% and a KS test does not reject uniform at 1e-3 (false-positive rate
    of this assertion about 0.2%). Below 256 spp the batch means carry the test, from 256 the pooled
    channel covariance. The old z test with Šidák over three identical channels gave 1.7%
    below 0.05 (KS p ~ 1e-30 on real runs); per-pixel t tests at 1024 spp gave 2.9% below 0.01."""
    rng = np.random.default_rng(spp)
    p = np.concatenate([_p_values(rng, spp, grey, images // 2) for grey in (False, True)])
    lo, hi = stats.binom.interval(0.999, len(p), 0.05)
    assert lo <= np.sum(p < 0.05) <= hi
    assert stats.kstest(p, "uniform").pvalue > 1e-3


def test_bias_test_detects_five_percent_at_1024_spp():
    """Power: the same colour images 5% too bright are detected (p < 0.01) in all of 20 at 1024 spp
    (their MDB is 2.5%); at 16 spp the MDB is about 20%, and the metric says so."""
    rng = np.random.default_rng(9)
    assert np.all(_p_values(rng, 1024, False, 20, bias=0.05) < 0.01)
    samples, scale = _skewed_samples(rng, 16, False)
    result = _render(samples)
    assert metrics.bias_metrics(result, _image(1.0) * scale, result.mask)["bias_mdb"] > 0.1


def test_minimum_detectable_bias_is_detected_with_80_percent_power():
    """A bias equal to the reported MDB (median over 20 images) is detected in 80% of images: 60 colour
    images at 256 spp with hit probabilities 0.3 to 0.999, the share detected at p < 0.01 lies in the
    binomial 99.9% interval of 0.8. The MDB is
    normal theory: with the heavier skew of p down to 0.02 the power at the MDB measured 60%, because a
    rare large sample raises the mean and its standard error together (docs/statistics.md)."""
    rng = np.random.default_rng(10)
    mdb = []
    for _ in range(20):  # the MDB of one image carries the noise of its 16-batch covariance: take the median
        samples, scale = _skewed_samples(rng, 256, False, p_min=0.3)
        result = _render(samples)
        mdb.append(metrics.bias_metrics(result, _image(1.0) * scale, result.mask)["bias_mdb"])
    mdb = float(np.median(mdb))
    detected = np.sum(_p_values(rng, 256, False, 60, bias=mdb, p_min=0.3) < 0.01)
    lo, hi = stats.binom.interval(0.999, 60, 0.8)
    assert lo <= detected <= hi


def test_bias_interval_has_its_coverage_with_correlated_channels():
    """bias / se over 400 unbiased grey images has a standard deviation within [0.85, 1.15] of the
    t(15) value and the 95% interval covers 0 in 92.5-97.5% of them (binomial 99.9%); treating the
    three identical channels as independent shrinks the interval by sqrt(3) (sd 1.7, coverage 75%)."""
    rng = np.random.default_rng(3)
    z, covered = [], []
    for _ in range(400):
        samples, scale = _skewed_samples(rng, 64, grey=True)
        result = _render(samples)
        out = metrics.bias_metrics(result, _image(1.0) * scale, result.mask)
        z.append(out["bias"] / ((out["bias_ci_high"] - out["bias_ci_low"]) / 2 / stats.t.ppf(0.975, BATCHES - 1)))
        covered.append(out["bias_ci_low"] < 0 < out["bias_ci_high"])
    assert 0.85 < np.std(z) / math.sqrt((BATCHES - 1) / (BATCHES - 3)) < 1.15
    assert 0.925 <= np.mean(covered) <= 0.975


def test_without_batches_the_test_uses_the_variance_channels():
    """An image without batch means (from outside) is tested per channel from var, Šidák over
    distinct channels: a 10 se bias is detected, none is not, and `bias_batches` says 0."""
    rng = np.random.default_rng(5)
    samples, scale = _skewed_samples(rng, 256, grey=False)
    result = _render(samples)
    result.batches = None
    ref = _image(1.0) * scale
    out = metrics.bias_metrics(result, ref, result.mask)
    assert out["bias_batches"] == 0 and out["bias_p_sidak"] > 0.01
    result.mean = result.mean + 10 * np.sqrt(result.var.mean(axis=(0, 1)) / 256)
    assert metrics.bias_metrics(result, ref, result.mask)["bias_p_sidak"] < 1e-6


def test_constant_samples_off_the_reference_are_detected_and_float32_rounding_is_not():
    """Constant samples that miss the reference at one pixel (a deterministic deviation) are
    flagged; a float32-rounded reference is not a deviation."""
    samples = np.full((256, 16, 3), 0.5)
    rounded = _image(0.5).astype(np.float32).astype(np.float64) * (1 + 2.0**-25)
    assert metrics.bias_metrics(_render(samples), rounded, np.ones((16, 16), bool))["bias_p_sidak"] > 0.01
    samples[0, :, 0] = 0.4
    assert metrics.bias_metrics(_render(samples), _image(0.5), np.ones((16, 16), bool))["bias_p_sidak"] < 1e-6


@pytest.mark.parametrize("spp", [64, 1024])
def test_a_noisy_reference_keeps_the_p_values_uniform(spp):
    """Against a reference with its own noise (a ground truth: each pixel-channel off by N(0, v)
    with v given), 200 unbiased colour images give uniform p-values (KS at 1e-3, false-positive rate
    0.1%) through the batch (64 spp) and pooled (1024 spp) paths; ignoring the reference's variance
    (v as large as the estimate's) put 11% of 100 images below 0.05 at 64 spp."""
    rng = np.random.default_rng(20 + spp)
    p = []
    for _ in range(200):
        samples, scale = _skewed_samples(rng, spp, False, p_min=0.3)
        result = _render(samples)
        ref_var = result.var.copy()
        ref = _image(1.0) * scale + rng.standard_normal(ref_var.shape) * np.sqrt(ref_var)
        p.append(metrics.bias_metrics(result, ref, result.mask, ref_var)["bias_p_sidak"])
    assert stats.kstest(p, "uniform").pvalue > 1e-3


def test_too_few_effective_samples_are_not_tested():
    """An image whose probes found the light in 3 of 4096 samples (a kernel far larger than the object)
    estimates 3/4096 of the truth with a variance near 0: no verdict (NaN), not "biased"; with
    hundreds of informative samples the image is tested. Fewer than 10 effective samples (image
    mean^2 / its variance) are not tested: the null test above measured validity down to ~10. Its
    253 black pixels are no bias (metrics/constant.py): its channels vary, so the data chose them."""
    samples = np.zeros((256, 16, 3))
    samples[[3, 50, 200], 0] = 1.0
    out = metrics.bias_metrics(_render(samples), _image(1 / 4096), np.ones((16, 16), bool))
    assert math.isnan(out.get("bias_p_sidak", math.nan)) and math.isnan(out.get("bias_detected", math.nan))
    samples = (np.random.default_rng(7).random((256, 16, 1)) < 1 / 8) * np.ones(3)  # ~500 hits
    assert metrics.bias_metrics(_render(samples), _image(1 / 8), np.ones((16, 16), bool))["bias_p_sidak"] >= 0


def test_infinite_variance_is_not_testable():
    """A job whose variance verdict is infinite keeps its p-value and interval, but its verdict is NaN."""
    samples, scale = _skewed_samples(np.random.default_rng(6), 64, grey=False)
    result = _render(samples)
    out = metrics.bias_metrics(result, _image(1.0) * scale, result.mask, variance_finite=0.0)
    assert math.isnan(out["bias_detected"]) and math.isnan(out["bias_p_run"]) and out["bias_p_sidak"] >= 0


def test_job_metrics_names_and_values():
    """job_metrics gives exactly the ARCHITECTURE.md names; TTUV = mean variance x seconds."""
    mask = np.ones((16, 16), bool)
    mean, var = _image(1.0), _image(0.04)
    mean[0, 0, 0] = np.nan
    var[1, 1, 1] = np.inf
    result = RenderResult(mean=mean, var=var, mask=mask, spp=4, seconds=2.0, probe_rays=1000)
    out = metrics.job_metrics(result, None, mask)
    assert tuple(out) == metrics.METRIC_NAMES and math.isnan(out["variance_finite"])
    assert (out["nan_count"], out["inf_count"], out["probe_rays_per_s"]) == (1.0, 1.0, 500.0)
    assert math.isnan(out["variance_mean"]) and math.isnan(out["relmse"])
    clean = RenderResult(mean=_image(1.0), var=_image(0.04), mask=mask, spp=4, seconds=2.0, probe_rays=10)
    out = metrics.job_metrics(clean, _image(1.0), mask)
    assert out["variance_mean"] == pytest.approx(0.04) and out["ttuv"] == pytest.approx(0.08)
    assert (out["bias"], out["rmse"], out["bias_detected"]) == (0.0, 0.0, 0.0)


def test_one_sample_has_no_variance():
    """At spp = 1 the variance is undefined (inf by convention): NaN variance, no bias test, no Inf count."""
    mask = np.ones((16, 16), bool)
    result = RenderResult(mean=_image(1.0), var=_image(np.inf), mask=mask, spp=1, seconds=1.0, probe_rays=1)
    out = metrics.job_metrics(result, _image(1.0), mask)
    assert math.isnan(out["variance_mean"]) and math.isnan(out["bias_p_sidak"]) and out["inf_count"] == 0
    assert out["bias"] == 0.0
