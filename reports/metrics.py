"""Image metrics of SPEC §6, over the pixels the camera sees.

Every function takes plain arrays: an estimate ``mean`` (H, W, 3), its
per-pixel variance of the mean ``var`` (H, W, 3), a reference image ``ref``
(the exact value or a ground truth) and a boolean ``mask`` (H, W). The
statistics are taken over the masked pixel-channels. `job_metrics` gathers
them under the metric names of docs/ARCHITECTURE.md.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats
from skimage.metrics import structural_similarity

RELMSE_EPSILON = 1e-2   # SPEC §6: relMSE = mean (img - ref)^2 / (ref^2 + eps)
BIAS_ALPHA = 0.01       # family-wise false-positive rate of the bias test (Šidák over pixel-channels)
CI_LEVEL = 0.95         # two-sided confidence level of the bias interval
SSIM_SIGMA = 1.5        # SPEC §6, skimage Gaussian window
SSIM_MIN_SIZE = 11      # skimage's window for sigma 1.5: 2 * int(3.5 * 1.5 + 0.5) + 1
TONEMAP_PERCENTILE = 99.0
MIN_PIXEL_TEST_SPP = 1024  # below, only the per-channel image tests (bias_test)
MIN_EFFECTIVE_SAMPLES = 100  # pixel-channels with fewer (mean^2 / var) are not t-tested
CONSTANT_SAMPLES = 1e-12  # a variance below (1e-12 mean)^2 is rounding: the samples were all equal
REF_PRECISION = 2.0**-24  # relative rounding of a float32 reference (EXR cache)

METRIC_NAMES = ("variance_mean", "bias", "bias_ci_low", "bias_ci_high", "bias_p_sidak", "bias_detected",
                "rmse", "relmse", "ssim", "ttuv", "seconds", "probe_rays_per_s", "nan_count", "inf_count")


def _masked(a: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The masked pixels of an (H, W, 3) array, shape (n, 3)."""
    return np.asarray(a, dtype=np.float64)[np.asarray(mask, dtype=bool)]


def variance_mean(var: np.ndarray, mask: np.ndarray) -> float:
    """Mean over the masked pixel-channels of the per-pixel variance of the estimate.

    Parameters
    ----------
    var : (H, W, 3) array
        Variance of the per-pixel mean (sample variance / spp).
    mask : (H, W) bool array

    Returns
    -------
    float
        NaN when no pixel is masked or the variance is undefined (spp = 1 gives inf).
    """
    v = _masked(var, mask)
    if v.size == 0 or not np.all(np.isfinite(v)):
        return math.nan
    return float(v.mean())


def bias(mean: np.ndarray, var: np.ndarray, ref: np.ndarray, mask: np.ndarray,
         ref_var: np.ndarray | None = None, level: float = CI_LEVEL) -> tuple[float, float, float]:
    """Mean signed error ``mean - ref`` over the masked pixel-channels, with its confidence interval.

    The pixels are independent estimates, so the variance of their average is
    ``sum(var + ref_var) / n^2`` and the interval is normal: ``b ± z_{(1+level)/2} · se``.

    Parameters
    ----------
    mean, var : (H, W, 3) arrays
        The estimate and its variance of the mean.
    ref : (H, W, 3) array
        The exact image, or a ground truth whose own variance is ``ref_var``.
    mask : (H, W) bool array
    ref_var : (H, W, 3) array, optional
        Variance of a noisy reference; zero for an exact one.
    level : float
        Two-sided confidence level.

    Returns
    -------
    (bias, ci_low, ci_high) : tuple of float
        The interval is NaN where the variance is undefined.
    """
    d = _masked(mean, mask) - _masked(ref, mask)
    if d.size == 0:
        return math.nan, math.nan, math.nan
    b = float(d.mean())
    total_var = _masked(var, mask) + (0.0 if ref_var is None else _masked(ref_var, mask))
    if not np.all(np.isfinite(total_var)):
        return b, math.nan, math.nan
    half = stats.norm.ppf(0.5 + level / 2) * math.sqrt(total_var.sum()) / d.size
    return b, b - half, b + half


def t_testable(mean: np.ndarray, var: np.ndarray, spp: int) -> np.ndarray:
    """Where a per-pixel t test of the mean is trustworthy (see `bias_test`): spp >= 1024,
    non-constant samples, and at least 100 effective samples ``mean^2 / var``."""
    mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ((spp >= MIN_PIXEL_TEST_SPP) & (var > (CONSTANT_SAMPLES * mean) ** 2)
                & (mean**2 / var >= MIN_EFFECTIVE_SAMPLES))


def bias_test(mean: np.ndarray, var: np.ndarray, ref: np.ndarray, mask: np.ndarray, spp: int,
              ref_var: np.ndarray | None = None, alpha: float = BIAS_ALPHA) -> tuple[float, bool]:
    """Šidák-corrected test of ``mean == ref``, per pixel-channel and per channel over the image.

    The tests, each two-sided, with ``s^2 = var + ref_var + (REF_PRECISION · ref)^2``
    (the last term is the rounding of a reference stored as float32 EXR):

    - per masked pixel-channel, Student t of ``d / s`` with ``spp - 1`` degrees
      of freedom (the variance is estimated from the same samples);
    - per channel, normal z of the image-mean error ``mean(d)`` over all masked
      pixels, with variance ``sum(var + ref_var) / n^2 + (REF_PRECISION · mean|ref|)^2``
      (a bias spread thinly over many pixels, or one in pixels the per-pixel
      test leaves out).

    The smallest p-value ``p_min`` over the ``m`` tests is corrected to
    ``1 - (1 - p_min)^m`` (Šidák), so that an unbiased estimator is flagged
    with probability ``alpha`` (family-wise false-positive rate 1% by default),
    as in Mitsuba's and pbrt's statistical tests.

    The t test needs near-normal sample means. Where the per-pixel samples are
    mostly zero with a few large ones (a shadowed pixel that rarely probes the
    light), the sample variance underestimates the spread and the test would
    flag an unbiased estimator. So a pixel-channel is t-tested only with at
    least ``MIN_EFFECTIVE_SAMPLES`` (100) effective samples ``mean^2 / var``
    (for non-negative samples with k non-zero values of similar size this is
    about k), and not when its samples are all equal (variance at rounding
    level: at low spp a pixel that finds the light with probability 0.99 often
    sees only equal samples). Below ``MIN_PIXEL_TEST_SPP`` (1024) no pixel is
    t-tested: with 31 of 32 samples lit, the one unlit sample makes the t
    statistic far more extreme than the binomial truth, and at 256 spp the
    skewed samples of lobe mode `single` with skin still gave a false positive
    (stability suite, reference, corner). Untested pixels still
    enter the per-channel tests (which need 100 effective samples over the image).
    Measured (tests/test_metrics.py): the family-wise rate stays near 1% for
    per-sample coefficients of variation up to about 7; heavier tails (a few
    hits per thousand samples) can still be flagged.

    Parameters
    ----------
    mean, var, ref, mask, ref_var
        As in `bias`.
    spp : int
        Samples per pixel of the estimate; the test needs ``spp >= 2``.
    alpha : float
        Family-wise false-positive rate.

    Returns
    -------
    (p_sidak, detected) : tuple
        ``(nan, False)`` when the test is undefined (spp < 2, no masked pixel, a NaN value).
    """
    m, r, v = _masked(mean, mask), _masked(ref, mask), _masked(var, mask)
    noise = v + (0.0 if ref_var is None else _masked(ref_var, mask))
    s2 = noise + (REF_PRECISION * r) ** 2
    d = m - r
    if spp < 2 or d.size == 0 or np.isnan(d).any() or not np.isfinite(s2).all():
        return math.nan, False
    testable = t_testable(m, v, spp)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_pixels = 2.0 * stats.t.sf(np.abs(d[testable]) / np.sqrt(s2[testable]), df=spp - 1)
        # the reference's rounding is systematic over the image: it does not average out
        s_image = np.sqrt(noise.sum(axis=0) / len(d) ** 2 + (REF_PRECISION * np.abs(r).mean(axis=0)) ** 2)
        d_image = d.mean(axis=0)
        z_image = np.where(s_image > 0, np.abs(d_image) / s_image, np.where(d_image == 0, 0.0, np.inf))
        image_testable = m.mean(axis=0) ** 2 / (v.sum(axis=0) / len(d) ** 2) >= MIN_EFFECTIVE_SAMPLES
    p = np.concatenate([p_pixels, 2.0 * stats.norm.sf(z_image[image_testable])])
    if p.size == 0:
        return math.nan, False
    p_min = float(p.min())
    p_sidak = -math.expm1(p.size * math.log1p(-p_min)) if p_min < 1 else 1.0  # 1 - (1 - p)^m, stable
    return p_sidak, bool(p_sidak < alpha)


def rmse(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """Root mean squared error over the masked pixel-channels."""
    d = _masked(mean, mask) - _masked(ref, mask)
    return float(np.sqrt(np.mean(d**2))) if d.size else math.nan


def relmse(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray, epsilon: float = RELMSE_EPSILON) -> float:
    """Relative MSE, mean of ``(img - ref)^2 / (ref^2 + epsilon)`` (SPEC §6, epsilon = 1e-2)."""
    img, r = _masked(mean, mask), _masked(ref, mask)
    return float(np.mean((img - r) ** 2 / (r**2 + epsilon))) if r.size else math.nan


def tonemap(img: np.ndarray, white: float) -> np.ndarray:
    """Linear image to [0, 1] display values: scale by ``1 / white``, clip, sRGB transfer curve.

    The sRGB curve (IEC 61966-2-1) is ``12.92 x`` below 0.0031308 and
    ``1.055 x^(1/2.4) - 0.055`` above. Both images of a comparison use the same
    ``white`` (taken from the reference: see `ssim`).
    """
    return srgb_encode(np.nan_to_num(np.asarray(img, dtype=np.float64) / white, nan=0.0))


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) of linear values clipped to [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def ssim(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """SSIM of the tone-mapped images (SPEC §6), averaged over the masked pixels.

    Both images go through `tonemap` with ``white`` = the 99th percentile of the
    reference over the mask (1 if that is not positive), unmasked pixels set to 0.
    The SSIM map is scikit-image's ``structural_similarity(..., gaussian_weights=True,
    sigma=1.5, use_sample_covariance=False, data_range=1, channel_axis=-1, full=True)``;
    its mean is taken over the masked pixels and channels (skimage's own mean
    covers the whole image, where a black background in both images would pull
    SSIM towards 1). Images smaller than the 11-pixel window give NaN.
    """
    mask = np.asarray(mask, dtype=bool)
    if min(mask.shape) < SSIM_MIN_SIZE or not mask.any():
        return math.nan
    white = float(np.percentile(_masked(ref, mask), TONEMAP_PERCENTILE))
    white = white if white > 0 and math.isfinite(white) else 1.0
    a = np.where(mask[..., None], tonemap(mean, white), 0.0)
    b = np.where(mask[..., None], tonemap(ref, white), 0.0)
    _, smap = structural_similarity(a, b, gaussian_weights=True, sigma=SSIM_SIGMA, use_sample_covariance=False,
                                    data_range=1.0, channel_axis=-1, full=True)
    return float(smap[mask].mean())


def ttuv(variance: float, seconds: float) -> float:
    """Time to unit variance, ``mean variance × seconds`` (SPEC §6; lower is better).

    With the variance of the mean falling as 1/spp and the time growing as spp,
    the product does not depend on spp: it is the inverse efficiency.
    """
    return variance * seconds


def rate(count: float, seconds: float) -> float:
    """Events per second (probe rays/s); NaN for a zero duration."""
    return count / seconds if seconds > 0 else math.nan


def nonfinite_counts(mean: np.ndarray, var: np.ndarray, spp: int) -> tuple[int, int]:
    """NaN and Inf counts over every pixel-channel of the estimate and of its variance.

    The variance is counted only for ``spp >= 2``: at one sample it is undefined
    and set to inf by convention (reference.render).
    """
    arrays = [np.asarray(mean)] + ([np.asarray(var)] if spp >= 2 else [])
    return sum(int(np.isnan(a).sum()) for a in arrays), sum(int(np.isinf(a).sum()) for a in arrays)


def job_metrics(result, reference_mean: np.ndarray | None, mask: np.ndarray,
                reference_var: np.ndarray | None = None) -> dict[str, float]:
    """Every metric of one job, keyed by the names of docs/ARCHITECTURE.md.

    Parameters
    ----------
    result : bssrdf_api.results.RenderResult
        The job's image.
    reference_mean : (H, W, 3) array or None
        The exact image or a ground truth; None gives NaN for the comparisons
        (bias, rmse, relmse, ssim).
    mask : (H, W) bool array
        Pixels to compare: seen by the camera in both images.
    reference_var : (H, W, 3) array, optional
        Variance of a noisy reference (a ground truth).

    Returns
    -------
    dict[str, float]
        One float per name in `METRIC_NAMES`; ``bias_detected`` is 0.0 or 1.0
        (NaN where the test is undefined).
    """
    v = variance_mean(result.var, mask)
    nan_count, inf_count = nonfinite_counts(result.mean, result.var, result.spp)
    out = dict.fromkeys(METRIC_NAMES, math.nan)
    out.update(variance_mean=v, ttuv=ttuv(v, result.seconds), seconds=float(result.seconds),
               probe_rays_per_s=rate(result.probe_rays, result.seconds),
               nan_count=float(nan_count), inf_count=float(inf_count))
    if reference_mean is not None:
        b, lo, hi = bias(result.mean, result.var, reference_mean, mask, reference_var)
        p, detected = bias_test(result.mean, result.var, reference_mean, mask, result.spp, reference_var)
        out.update(bias=b, bias_ci_low=lo, bias_ci_high=hi, bias_p_sidak=p,
                   bias_detected=math.nan if math.isnan(p) else float(detected),
                   rmse=rmse(result.mean, reference_mean, mask), relmse=relmse(result.mean, reference_mean, mask),
                   ssim=ssim(result.mean, reference_mean, mask))
    return out
