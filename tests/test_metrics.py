"""The metrics of SPEC §6 against known values, and the bias test's calibration and power."""

import math

import numpy as np
import pytest

from bssrdf_api.results import RenderResult
from reports import metrics


def _image(value, shape=(16, 16)):
    return np.full(shape + (3,), value, dtype=np.float64)


def _noisy_render(rng, ref, spp, bias=0.0):
    """An estimate of ``ref + bias`` from ``spp`` unit-variance normal samples per pixel-channel."""
    samples = ref[None] + bias + rng.standard_normal((spp,) + ref.shape)
    return samples.mean(axis=0), samples.var(axis=0, ddof=1) / spp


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


def test_bias_interval_covers_zero_for_an_unbiased_estimate_and_not_for_a_biased_one():
    """The 95% interval of the mean error holds 0 without bias and excludes it with a bias of 5 se."""
    rng = np.random.default_rng(3)
    ref = _image(0.5)
    mask = np.ones((16, 16), bool)
    mean, var = _noisy_render(rng, ref, spp=64)
    b, lo, hi = metrics.bias(mean, var, ref, mask)
    assert lo < 0 < hi and lo < b < hi
    se = (hi - lo) / 2 / 1.959964
    mean, var = _noisy_render(rng, ref, spp=64, bias=5 * se)
    _, lo, _ = metrics.bias(mean, var, ref, mask)
    assert lo > 0


def test_few_nonzero_samples_are_not_tested():
    """A shadowed pixel where 1 of 32 samples reached the light (estimate = its standard error,
    far below the reference) is not flagged: a t test there would reject at p ~ 1e-20."""
    ref = _image(0.5)
    mean, var = _image(0.5), _image(0.0004)
    mean[2, 2, 0], var[2, 2, 0] = 0.01, 0.01**2
    assert metrics.bias_test(mean, var, ref, np.ones((16, 16), bool), spp=32)[1] is False


def _skewed_render(rng, hit_probability, spp):
    """Unbiased estimates of 1 from non-negative samples that are mostly zero: 1/p with probability p
    (a pixel whose probes reach the light with probability p), per pixel-channel."""
    samples = (rng.random((spp,) + hit_probability.shape) < hit_probability) / hit_probability
    return samples.mean(axis=0), samples.var(axis=0, ddof=1) / spp


def test_sidak_bias_test_false_positive_rate():
    """Unbiased 16x16x3 images: 200 of normal samples at 256 spp, 200 of skewed non-negative samples
    (hit probability 0.02 to 0.999 across the image, per-sample CV up to 7) at 256 spp and 400 at 32 spp.
    The Šidák-corrected test (alpha = 1% family-wise) flags about 1% of each set; more than 7 of 200
    (or 11 of 400) has probability < 1e-3 under Binomial(n, 0.01). An uncorrected test (flags nearly
    every image), a z test on the estimated variance (136 of 400 normal images at 16 spp), or t tests
    on pixels with few non-zero samples (about 5% of skewed images at 32 spp) fail."""
    rng = np.random.default_rng(4)
    ref = _image(0.5)
    mask = np.ones((16, 16), bool)
    flagged = sum(metrics.bias_test(*_noisy_render(rng, ref, spp=1024), ref, mask, spp=1024)[1] for _ in range(200))
    assert flagged <= 7
    p_hit = np.broadcast_to(np.geomspace(0.02, 0.999, 16)[None, :, None], (16, 16, 3))
    flagged = sum(metrics.bias_test(*_skewed_render(rng, p_hit, spp=1024), _image(1.0), mask, spp=1024)[1]
                  for _ in range(200))
    assert flagged <= 7
    flagged = sum(metrics.bias_test(*_skewed_render(rng, p_hit, spp=32), _image(1.0), mask, spp=32)[1]
                  for _ in range(400))
    assert flagged <= 11


def test_sidak_bias_test_detects_one_biased_pixel():
    """A single pixel off by 10 standard errors among 768 pixel-channels is detected."""
    rng = np.random.default_rng(5)
    ref = _image(0.5)
    mean, var = _noisy_render(rng, ref, spp=1024)
    mean[3, 4, 1] += 10 * math.sqrt(var[3, 4, 1])
    p, detected = metrics.bias_test(mean, var, ref, np.ones((16, 16), bool), spp=1024)
    assert detected and p < 1e-6


def test_constant_samples_off_the_reference_are_detected_and_float32_rounding_is_not():
    """Constant samples that miss the reference at one pixel (a deterministic deviation) are
    flagged by the image-wide test; a float32-rounded reference is not a deviation."""
    ref = _image(0.5)
    mask = np.ones((16, 16), bool)
    mean, var = ref.copy(), np.zeros_like(ref)
    rounded = ref.astype(np.float32).astype(np.float64) * (1 + 2.0**-25)
    assert metrics.bias_test(mean, var, rounded, mask, spp=8)[1] is False
    mean[0, 0, 0] = 0.4
    assert metrics.bias_test(mean, var, ref, mask, spp=8)[1] is True


def test_job_metrics_names_and_values():
    """job_metrics gives exactly the ARCHITECTURE.md names; TTUV = mean variance x seconds."""
    mask = np.ones((16, 16), bool)
    mean, var = _image(1.0), _image(0.04)
    mean[0, 0, 0] = np.nan
    var[1, 1, 1] = np.inf
    result = RenderResult(mean=mean, var=var, mask=mask, spp=4, seconds=2.0, probe_rays=1000)
    out = metrics.job_metrics(result, None, mask)
    assert tuple(out) == metrics.METRIC_NAMES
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
