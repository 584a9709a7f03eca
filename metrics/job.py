"""Image metrics of SPEC §6, over the pixels the camera sees.

Every function takes plain arrays: an estimate ``mean`` (H, W, 3), its
per-pixel variance of the mean ``var`` (H, W, 3), a reference image ``ref``
(the exact value or a ground truth) and a boolean ``mask`` (H, W). The
statistics are taken over the masked pixel-channels. `job_metrics` gathers
them under the metric names of docs/ARCHITECTURE.md as a short composition:
`bias_metrics` (metrics/bias.py), `variance_metrics` (metrics/variance_verdict.py) and
the image comparisons; `job_metrics_and_maps` also hands back the per-pixel maps the
report shows (the HDR-FLIP map), for the store to keep beside the image.
docs/statistics.md states every test's rates.
"""

from __future__ import annotations

import math

import numpy as np
from skimage.metrics import structural_similarity

from metrics import bias, variance_verdict
from metrics.constant import CONSTANT_SAMPLES
from metrics.flip import flip_map, map_mean
from metrics.footprint import FOOTPRINT_NAMES, footprint
from metrics.timing import TIMING_NAMES, timing
from metrics.uniformity import UNIFORMITY_NAMES, uniformity

RELMSE_EPSILON = 1e-2   # SPEC §6: relMSE = mean (img - ref)^2 / (ref^2 + eps)
BIAS_ALPHA = bias.BIAS_ALPHA  # level of a job's bias test (and, through Holm in the store, of a whole run)
CI_LEVEL = 0.95         # two-sided confidence level of the bias interval
SSIM_SIGMA = 1.5        # SPEC §6, skimage Gaussian window
SSIM_MIN_SIZE = 11      # skimage's window for sigma 1.5: 2 * int(3.5 * 1.5 + 0.5) + 1
TONEMAP_PERCENTILE = 99.0
MIN_PIXEL_TEST_SPP = 1024  # below, no per-pixel t test in the significance map (t_testable)
MIN_EFFECTIVE_SAMPLES = 100  # pixel-channels with fewer (mean^2 / var) are not t-tested
FLOAT32_MAX = float(np.finfo(np.float32).max)  # beyond it a stored (float32 EXR) pixel is Inf

METRIC_NAMES = ("variance_mean", "bias", "bias_ci_low", "bias_ci_high", "bias_stderr", "bias_p_sidak",
                "bias_p_run", "bias_detected", "bias_mdb", "bias_batches", "bias_skewness", "bias_effective",
                "bias_constant", "bias_test_joint", "bias_test_rank", "bias_test_dof", "broken_nan", "broken_inf",
                "variance_finite", "tail_index",
                "tail_index_low", "tail_index_high", "max_sample_ratio", "min_denominator", "rmse", "relmse",
                "relative_error", "reference_noise",
                "ssim", "flip", "ttuv", "seconds", "probe_rays_per_s", "nan_count", "inf_count") \
    + UNIFORMITY_NAMES + TIMING_NAMES + FOOTPRINT_NAMES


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


def bias_metrics(result, ref: np.ndarray, mask: np.ndarray, ref_var: np.ndarray | None = None,
                 variance_finite: float = math.nan, alpha: float = BIAS_ALPHA, level: float = CI_LEVEL) -> dict:
    """The bias of the image mean against `ref`: its interval, the job's p-value, the verdict and the MDB.

    The test and interval are `metrics.bias` (the pooled channel covariance from 256 spp, batch
    means below, the variance channels alone when the result has neither). ``bias`` is the mean
    over masked pixel-channels of ``mean - ref``; the interval is ``bias ± q se`` with the
    channels' covariance in ``se``. ``bias_p_run`` is the
    p-value of a run of this one job (the store Holm-adjusts it over a run); ``bias_detected``
    is ``bias_p_run < alpha``, NaN (not testable) when the variance verdict is infinite. With
    too few effective samples or a skewed error (`metrics.bias.testable`) only ``bias``,
    ``bias_effective`` (the image mean's effective samples) and ``bias_skewness`` (the error's
    skewness under the null) are given, unless the image has no variance in a channel and pixels
    whose samples did not vary miss the exact value (``bias_constant`` pixel-channels,
    metrics.constant): their bound is then the p-value and the verdict (no interval, no MDB).
    ``bias_mdb`` is the relative bias detected with 80% power at level `alpha`; ``bias_test_joint``,
    ``bias_test_rank`` and ``bias_test_dof`` (`metrics.bias.mdb_shape`) let the store give it at the
    run-level verdict's level (``bias_mdb_run``).
    """
    err = bias.image_error(result.mean, result.var, ref, mask, result.spp, ref_var,
                           getattr(result, "batches", None), getattr(result, "cov", None),
                           getattr(result, "m3", None))
    if err is None:
        d = _masked(result.mean, mask) - _masked(ref, mask)
        return {"bias": float(d.mean()) if d.size and np.all(np.isfinite(d)) else math.nan}
    b = float(err.d.mean())
    out = {"bias": b, "bias_batches": float(err.batches), "bias_skewness": err.skewness,
           "bias_effective": err.effective, "bias_constant": float(err.constant)}
    p = bias.p_value(err)
    if math.isnan(p):  # too few effective samples or too skewed, and no constant pixels to judge it
        return out
    testable = variance_finite != 0.0
    out.update(bias_p_sidak=p, bias_p_run=p if testable else math.nan,
               bias_detected=float(p < alpha) if testable else math.nan)
    if not bias.testable(err):  # judged by its constant pixels alone: no interval, no MDB
        return out
    se, q = bias.interval(err, level)
    joint, rank, dof = bias.mdb_shape(err)
    return dict(out, bias_ci_low=b - q * se, bias_ci_high=b + q * se, bias_stderr=se,
                bias_mdb=bias.minimum_detectable_bias(err, alpha), bias_test_joint=joint,
                bias_test_rank=float(rank), bias_test_dof=dof)


def variance_metrics(result, mask: np.ndarray) -> dict:
    """The variance verdict (metrics.variance_verdict) from the result's tail, and its evidence.

    ``variance_finite`` is 1 (finite), 0 (infinite) or NaN (unknown, or no tail in the result);
    ``max_sample_ratio`` is the largest single sample over its pixel's mean; ``min_denominator``
    the smallest axis-MIS denominator the implementation reports (NaN when it does not).
    """
    out = {name: math.nan if getattr(result, name, None) is None else float(getattr(result, name))
           for name in ("max_sample_ratio", "min_denominator")}
    if getattr(result, "tail", None) is None:
        return out
    alpha, lo, hi, _ = variance_verdict.tail_index(result.tail, int(np.sum(mask)) * result.spp)
    return dict(out, variance_finite=variance_verdict.verdict(alpha, lo), tail_index=alpha, tail_index_low=lo,
                tail_index_high=hi)


def t_testable(mean: np.ndarray, var: np.ndarray, spp: int) -> np.ndarray:
    """Where a per-pixel t test of the mean is trustworthy (the report's significance map,
    reports/images.py): spp >= 1024, non-constant samples, and at least 100 effective samples
    ``mean^2 / var``. Below that, mostly-zero samples make the t statistic far more extreme than
    the truth (a shadowed pixel that rarely probes the light)."""
    mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ((spp >= MIN_PIXEL_TEST_SPP) & (var > (CONSTANT_SAMPLES * mean) ** 2)
                & (mean**2 / var >= MIN_EFFECTIVE_SAMPLES))


def rmse(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """Root mean squared error over the masked pixel-channels."""
    d = _masked(mean, mask) - _masked(ref, mask)
    return float(np.sqrt(np.mean(d**2))) if d.size else math.nan


def relmse(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray, epsilon: float = RELMSE_EPSILON) -> float:
    """Relative MSE, mean of ``(img - ref)^2 / (ref^2 + epsilon)`` (SPEC §6, epsilon = 1e-2)."""
    img, r = _masked(mean, mask), _masked(ref, mask)
    return float(np.mean((img - r) ** 2 / (r**2 + epsilon))) if r.size else math.nan


def relative_error(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """The image's relative RMS error ``sqrt(Σ (img - ref)² / Σ ref²)`` over the masked pixel-channels
    (the point cloud's error, docs/point-clouds.md); NaN for a black reference."""
    d, r = _masked(mean, mask) - _masked(ref, mask), _masked(ref, mask)
    scale = float((r**2).sum())
    return float(np.sqrt((d**2).sum() / scale)) if scale > 0 else math.nan


def reference_noise(ref: np.ndarray, ref_var: np.ndarray | None, mask: np.ndarray) -> float:
    """A noisy reference's own relative RMS error ``sqrt(Σ ref_var / Σ ref²)``, the part of
    `relative_error` its noise adds in quadrature; 0 for an exact reference."""
    if ref_var is None:
        return 0.0
    scale = float((_masked(ref, mask) ** 2).sum())
    return float(np.sqrt(_masked(ref_var, mask).sum() / scale)) if scale > 0 else math.nan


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


def broken_pixels(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> tuple[int, int]:
    """Masked pixels whose estimate is NaN (in any channel) or else infinite where the reference is
    finite in every channel: a job with any is *broken* (SPEC §6), a failure and never a metric. A
    value beyond float32's range counts as infinite: the stored image (float32 EXR) holds it as Inf."""
    mean = np.asarray(mean, dtype=np.float64)
    where = np.asarray(mask, dtype=bool) & np.isfinite(np.asarray(ref, dtype=np.float64)).all(axis=-1)
    nan = where & np.isnan(mean).any(axis=-1)
    inf = where & ~nan & (np.abs(mean) > FLOAT32_MAX).any(axis=-1)
    return int(nan.sum()), int(inf.sum())


def broken_text(row) -> str | None:
    """``broken: N NaN, M Inf pixels`` for a metrics row (dict or Series) with broken pixels, else None."""
    nan, inf = (float(row.get(k, math.nan) or 0.0) for k in ("broken_nan", "broken_inf"))
    nan, inf = (0.0 if math.isnan(v) else v for v in (nan, inf))
    return f"broken: {int(nan)} NaN, {int(inf)} Inf pixels" if nan or inf else None


def job_metrics(result, reference_mean: np.ndarray | None, mask: np.ndarray,
                reference_var: np.ndarray | None = None) -> dict[str, float]:
    """Every metric of one job, keyed by the names of docs/ARCHITECTURE.md (`job_metrics_and_maps`'s
    first part; its parameters and returns)."""
    return job_metrics_and_maps(result, reference_mean, mask, reference_var)[0]


def job_metrics_and_maps(result, reference_mean: np.ndarray | None, mask: np.ndarray,
                         reference_var: np.ndarray | None = None) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Every metric of one job, keyed by the names of docs/ARCHITECTURE.md, and its comparison maps.

    Parameters
    ----------
    result : bssrdf_api.results.RenderResult
        The job's image; its optional batch means and tail feed the bias test and the variance
        verdict (without them: the test falls back on the variance channels, the verdict is NaN).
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
        (NaN where the test is undefined or the variance is not finite). ``broken_nan`` and
        ``broken_inf`` count the pixels of `broken_pixels`; with any, the comparisons, the bias test
        and the efficiency are NaN (the job is broken, a failure).
    dict[str, ndarray]
        ``flip``: the HDR-FLIP map (H, W) whose masked mean is the ``flip`` metric, 0 outside the
        mask (the EXR channel ``flip``, bssrdf_api.exr); empty without a reference, with a black one or an empty mask.
    """
    v = variance_mean(result.var, mask)
    nan_count, inf_count = nonfinite_counts(result.mean, result.var, result.spp)
    out = dict.fromkeys(METRIC_NAMES, math.nan)
    out.update(variance_mean=v, ttuv=ttuv(v, result.seconds), seconds=float(result.seconds),
               probe_rays_per_s=rate(result.probe_rays, result.seconds),
               nan_count=float(nan_count), inf_count=float(inf_count))
    out.update(variance_metrics(result, mask))
    out.update(uniformity(result.mean, result.var, mask, result.spp), **timing(result), **footprint(result))
    maps = {}
    if reference_mean is not None:
        nan_pixels, inf_pixels = broken_pixels(result.mean, reference_mean, mask)
        out.update(broken_nan=float(nan_pixels), broken_inf=float(inf_pixels))
        if nan_pixels or inf_pixels:  # a failure, never a number: no comparison, no efficiency
            out.update(variance_mean=math.nan, ttuv=math.nan)
            return out, maps
        out.update(bias_metrics(result, reference_mean, mask, reference_var, out["variance_finite"]))
        error = flip_map(result.mean, reference_mean, mask)
        out.update(rmse=rmse(result.mean, reference_mean, mask), relmse=relmse(result.mean, reference_mean, mask),
                   relative_error=relative_error(result.mean, reference_mean, mask),
                   reference_noise=reference_noise(reference_mean, reference_var, mask),
                   ssim=ssim(result.mean, reference_mean, mask), flip=map_mean(error, mask))
        if error is not None:
            maps["flip"] = np.where(np.asarray(mask, dtype=bool), error, 0.0)
    return out, maps
