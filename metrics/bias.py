"""The bias test of one job: is the image mean the reference's? (SPEC §6, docs/statistics.md)

The test is on the image-mean error vector ``d = mean over masked pixels of
(estimate - reference)``, one value per channel, tested jointly. Its
covariance comes from, in this order:

- **the pooled per-pixel covariance** (``var`` and ``cov`` channels), at
  ``spp >= POOLED_MIN_SPP``: ``sum_i C_i / n^2``, estimated from all
  ``n (spp - 1)`` degrees of freedom, so ``d' C^-1 d ~ chi^2(p)``;
- **batch means** (bssrdf_api.batches), below that: the image-mean error of
  each of the ``B`` batches, ``M_b``, is an independent replica of ``d``, and
  Hotelling's ``T^2 = B d' S^-1 d`` is ``p (B-1) / (B-p) F(p, B-p)`` under the
  null (Hotelling 1931) whatever the per-pixel distributions (valid at 1 spp);
- **the variance channels alone** (an image from outside, an old EXR): per
  channel z, Šidák over the distinct channels (valid for any correlation:
  Šidák 1967); the interval bounds the unknown channel covariance from above.

``p`` is the rank of the covariance: a grey profile gives three identical
channels, rank 1. Against a noisy reference (a ground truth, whose channel
covariance is unknown) each channel is tested alone (Welch t with
Satterthwaite's degrees of freedom for batches), Šidák over the distinct
channels. A float32 reference's rounding (2^-24 relative, systematic over the
image) is added to the error's variance. Against an exact reference, an image the test holds
back that has no variance in a channel (a black image) is judged by its pixels whose samples did
not vary yet miss the exact value (metrics.constant). Against a noisy reference an estimate whose
samples never vary adds no noise: the reference's variance carries the test. Measured
calibration and power: docs/statistics.md.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from bssrdf_api.batches import batch_counts
from metrics.constant import constant_bound, constant_off
from metrics.sidak import sidak_level, sidak_p

BIAS_ALPHA = 0.01         # level of a job's own test, and of its `bias_mdb` (metrics.job)
REF_PRECISION = 2.0**-24  # relative rounding of a float32 reference (EXR cache)
POOLED_MIN_SPP = 256      # from here on each pixel's own covariance is used (below: the batches)
MIN_EFFECTIVE_SAMPLES = 10   # image mean^2 / its variance below this: too few informative samples to test
SKEWNESS_MAX = 0.1        # |skewness| of the image-mean error above this: its normal (t, F) law does not hold
RANK_TOLERANCE = 1e-9     # eigenvalues of the error covariance below this share of the largest are rounding


@dataclass
class ImageError:
    """The image-mean error per channel and what its distribution is known from."""

    d: np.ndarray       # (3,) image-mean error, estimate - reference
    cov: np.ndarray     # (3, 3) covariance of d (off-diagonals meaningful only when `joint`)
    dof: np.ndarray     # (3,) degrees of freedom of each channel's variance (inf: known)
    joint: bool         # full covariance known (with `joint_dof` dof): Hotelling / chi-square applies
    joint_dof: float    # degrees of freedom of the covariance: batches - 1, or inf (pooled)
    batches: int        # batches used (0: none)
    ref_level: np.ndarray  # (3,) image mean of the reference
    effective: float    # effective samples of the image mean, max over channels of mean^2 / own variance
    skewness: float = math.nan  # |skewness| of the error under the null, max over channels (NaN: no m3)
    constant: int = 0        # masked pixel-channels whose samples did not vary yet miss the exact value
    constant_p: float = 1.0  # the p-value bound of those pixels (metrics.constant)


def batch_errors(batches: np.ndarray, ref: np.ndarray, mask: np.ndarray, spp: int) -> np.ndarray:
    """Image-mean error ``M_b`` of each non-empty batch, shape (B', 3).

    ``M_b = sum_i n_ib (batch mean_ib - ref_i) / sum_i n_ib`` over the masked pixels ``i``, with the
    counts ``n_ib`` of bssrdf_api.batches.
    """
    mask = np.asarray(mask, dtype=bool)
    counts = batch_counts(np.flatnonzero(mask), spp, batches.shape[2]).astype(np.float64)   # (n, B)
    diff = batches[mask] - np.asarray(ref, dtype=np.float64)[mask][:, None, :]               # (n, B, 3)
    total = counts.sum(axis=0)
    sums = np.einsum("nb,nbc->bc", counts, np.where(counts[..., None] > 0, diff, 0.0))
    keep = total > 0
    return sums[keep] / total[keep, None]


def error_skewness(mean, var, m3, ref, mask, spp) -> float:
    """Skewness of the image-mean error under the null, ``max_c |k3_c| / k2_c^1.5``, from each pixel's
    moments about its reference value (exact centres under the null, so valid from one sample).

    With ``delta = mean - ref``, ``M2 = var spp (spp - 1)`` and ``M3 = m3 spp^3`` (bssrdf_api.exr):
    ``sum_s (x_s - ref)^2 = M2 + spp delta^2`` and ``sum_s (x_s - ref)^3 = M3 + 3 delta M2 + spp delta^3``,
    whose sums over the pixels estimate ``k2`` and ``k3`` of the sum of all samples without bias
    under the null. NaN without `m3`.
    """
    if m3 is None:
        return math.nan
    mask = np.asarray(mask, dtype=bool)
    delta = np.asarray(mean, dtype=np.float64)[mask] - np.asarray(ref, dtype=np.float64)[mask]
    m2 = np.asarray(var, dtype=np.float64)[mask] * spp * (spp - 1) if spp > 1 else np.zeros_like(delta)
    s2 = np.sum(m2 + spp * delta**2, axis=0)
    s3 = np.sum(np.asarray(m3, dtype=np.float64)[mask] * float(spp) ** 3 + 3 * delta * m2 + spp * delta**3, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(s2 > 0, np.abs(s3) / s2**1.5, 0.0)
    return float(np.max(g)) if np.all(np.isfinite(g)) else math.nan


def image_error(mean, var, ref, mask, spp, ref_var=None, batches=None, cov=None, m3=None) -> ImageError | None:
    """The image-mean error and its covariance; None when undefined (no pixel, NaN, no variance)."""
    err = _image_error(mean, var, ref, mask, spp, ref_var, batches, cov)
    if err is not None and ref_var is None:
        err.skewness = error_skewness(mean, var, m3, ref, mask, spp)
        off = constant_off(mean, var, ref, mask, spp)
        err.constant, err.constant_p = int(off[np.asarray(mask, dtype=bool)].sum()), constant_bound(mean, var, ref, off, mask, spp)
    return err


def _image_error(mean, var, ref, mask, spp, ref_var, batches, cov) -> ImageError | None:
    mask = np.asarray(mask, dtype=bool)
    m, r = np.asarray(mean, dtype=np.float64)[mask], np.asarray(ref, dtype=np.float64)[mask]
    n = len(m)
    if n == 0 or not np.all(np.isfinite(m - r)):
        return None
    noisy = ref_var is not None
    d = (m - r).mean(axis=0)
    extra = (REF_PRECISION * np.abs(r).mean(axis=0)) ** 2
    if ref_var is not None:
        extra = extra + np.asarray(ref_var, dtype=np.float64)[mask].sum(axis=0) / n**2
    v = np.asarray(var, dtype=np.float64)[mask]
    if cov is not None and spp >= POOLED_MIN_SPP and np.all(np.isfinite(v)):
        c = np.asarray(cov, dtype=np.float64)[mask].sum(axis=0) / n**2
        pooled = np.diag(v.sum(axis=0) / n**2)
        pooled[0, 1] = pooled[1, 0] = c[0]
        pooled[0, 2] = pooled[2, 0] = c[1]
        pooled[1, 2] = pooled[2, 1] = c[2]
        return ImageError(d, pooled + np.diag(extra), np.full(3, np.inf), ref_var is None, math.inf, 0,
                          r.mean(axis=0), _effective(m, np.diag(pooled), noisy))
    if batches is not None:
        errors = batch_errors(np.asarray(batches, dtype=np.float64), ref, mask, spp)
        b = len(errors)
        if b >= 5 and np.all(np.isfinite(errors)):
            s = np.cov(errors, rowvar=False) / b
            own = np.diag(s)
            with np.errstate(divide="ignore", invalid="ignore"):  # Welch-Satterthwaite, the reference's dof infinite
                dof = np.where(own > 0, (own + extra) ** 2 / (own**2 / (b - 1)), np.inf)
            return ImageError(d, s + np.diag(extra), dof, ref_var is None, b - 1, b, r.mean(axis=0),
                              _effective(m, own, noisy))
    if spp < 2 or not np.all(np.isfinite(v)):
        return None
    return ImageError(d, np.diag(v.sum(axis=0) / n**2 + extra), np.full(3, np.inf), False, math.inf, 0,
                      r.mean(axis=0), _effective(m, v.sum(axis=0) / n**2, noisy))


def _effective(m: np.ndarray, own: np.ndarray, noisy: bool = False) -> float:
    """Effective samples of the image mean, ``max_c mean_c^2 / var_c`` (for non-negative samples with
    k non-zero values of similar size, about k): inf for constant non-zero samples, 0 without any;
    against a `noisy` reference inf for any constant samples (the error's law is the reference's)."""
    level = m.mean(axis=0) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(own > 0, level / own, np.where((level > 0) | noisy, np.inf, 0.0))
    return float(ratio.max())


def _principal(cov: np.ndarray):
    """Eigenvalues and eigenvectors of `cov` above the rounding level (the error's rank)."""
    values, vectors = np.linalg.eigh(cov)
    keep = values > RANK_TOLERANCE * max(values.max(), 0.0)
    return values[keep], vectors[:, keep]


def distinct_channels(err: ImageError) -> np.ndarray:
    """Indices of the channels whose error and variance are not copies of an earlier one."""
    keep = []
    for c in range(3):
        if not any(err.d[c] == err.d[k] and err.cov[c, c] == err.cov[k, k] for k in keep):
            keep.append(c)
    return np.array(keep)


def testable(err: ImageError) -> bool:
    """Whether the error's law is near enough to normal for `p_value`: at least `MIN_EFFECTIVE_SAMPLES`
    effective samples and a skewness of at most `SKEWNESS_MAX` (unknown skewness: tested).

    An image whose probes almost never found the light has a variance estimate of about 0 and an
    estimate far below the truth (a kernel of 350 mm around a 1 mm cube at 256 spp: 0.2 expected
    hits in the image). A skewed error (rare large samples: uniform-disk over skin's 9.6 mm radius
    finds the narrowest lobe with probability ~1e-3) is mostly below its mean with a variance
    estimate that misses the rare samples: the test rejects far more often than its level. By
    Edgeworth's expansion of the studentized mean (Hall 1992, §2.6) the two-sided size error grows
    as ``g^2 z^5 phi(z) / 9``: at ``g = 0.1`` about 20% of a 1% level. Measured: docs/statistics.md.
    """
    return err.effective >= MIN_EFFECTIVE_SAMPLES and not err.skewness > SKEWNESS_MAX


def p_value(err: ImageError) -> float:
    """The job's p-value under ``E[d] = 0``: Hotelling's T² (chi-square with a known covariance) when
    `joint`, else Šidák over the channels' tests. An image the test holds back whose samples did not
    vary in any pixel of a channel (a black image) is judged by its constant pixels off the exact
    value (``err.constant``): their bound (metrics.constant) is its p-value; otherwise NaN. In a
    testable image such pixels are part of the image-mean error the test sees."""
    if testable(err):
        return _variance_p_value(err)
    return err.constant_p if err.constant_p < 1.0 else math.nan


def _variance_p_value(err: ImageError) -> float:
    if err.joint:
        values, vectors = _principal(err.cov)
        if values.size == 0:
            return 1.0 if np.all(err.d == 0) else 0.0
        p, nu = values.size, err.joint_dof
        t2 = float(np.sum((vectors.T @ err.d) ** 2 / values))
        if math.isinf(nu):
            return float(stats.chi2.sf(t2, p))
        return float(stats.f.sf(t2 * (nu + 1 - p) / (p * nu), p, nu + 1 - p))
    channels = distinct_channels(err)
    se = np.sqrt(np.diag(err.cov)[channels])
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(se > 0, np.abs(err.d[channels]) / se, np.where(err.d[channels] == 0, 0.0, np.inf))
    p_min = float(np.min(2.0 * stats.t.sf(z, err.dof[channels])))
    return sidak_p(p_min, len(channels))


def interval(err: ImageError, level: float) -> tuple[float, float]:
    """Half-width basis of the mean error over channels: its standard error and the quantile to use.

    With the full covariance, ``se^2 = 1' cov 1 / 9``; without it, the channels' standard errors are
    averaged (the largest the unknown correlation can make it).
    """
    if err.joint or err.batches:
        se = math.sqrt(max(float(np.ones(3) @ err.cov @ np.ones(3)), 0.0)) / 3
        dof = err.joint_dof if err.joint else float(np.min(err.dof))
    else:
        se, dof = float(np.sqrt(np.diag(err.cov)).mean()), math.inf
    return se, float(stats.t.ppf(0.5 + level / 2, dof))


@functools.lru_cache(maxsize=256)
def detectable_noncentrality(alpha: float, power: float, p: int, nu: float) -> float:
    """The non-centrality at which the level-`alpha` test of `p_value` (chi-square with `p` dof, or
    Hotelling's F with `p`, `nu` + 1 - `p`) rejects with probability `power`; the same for every job of
    one (p, nu), so solved once."""
    if math.isinf(nu):
        crit = stats.chi2.isf(alpha, p)
        return optimize.brentq(lambda lam: stats.ncx2.sf(crit, p, lam) - power, 0.0, 1e6)
    crit = stats.f.isf(alpha, p, nu + 1 - p)
    return optimize.brentq(lambda lam: stats.ncf.sf(crit, p, nu + 1 - p, lam) - power, 0.0, 1e6)


def minimum_detectable_bias(err: ImageError, alpha: float, power: float = 0.8) -> float:
    """The relative bias ``delta`` (estimate = (1 + delta) reference, every channel) that the test
    of `p_value` detects with probability `power` at level `alpha` (non-central F or t)."""
    level = err.ref_level
    if not np.any(level != 0):
        return math.nan
    if err.joint:
        values, vectors = _principal(err.cov)
        if values.size == 0:
            return 0.0
        nc = detectable_noncentrality(float(alpha), float(power), int(values.size), float(err.joint_dof))
        return math.sqrt(nc / float(np.sum((vectors.T @ level) ** 2 / values)))
    channels = distinct_channels(err)
    per_test = sidak_level(alpha, len(channels))
    se = np.sqrt(np.diag(err.cov)[channels])
    dof = err.dof[channels]
    shift = stats.t.isf(per_test / 2, dof) + stats.t.ppf(power, dof)
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.min(np.where(level[channels] != 0, shift * se / np.abs(level[channels]), np.inf)))


def mdb_shape(err: ImageError) -> tuple[float, int, float]:
    """What the MDB's dependence on the level is made of: ``(joint, rank, dof)``, 1.0 with the
    covariance's rank and ``joint_dof`` for the joint test, 0.0 with the distinct channels' count and
    the degrees of freedom of the channel whose MDB is the smallest for the channels' tests
    (`rescale_mdb` takes them; the store keeps them as metrics)."""
    if err.joint:
        return 1.0, int(_principal(err.cov)[0].size), float(err.joint_dof)
    channels = distinct_channels(err)
    se, level = np.sqrt(np.diag(err.cov)[channels]), np.abs(err.ref_level[channels])
    with np.errstate(divide="ignore", invalid="ignore"):
        best = int(np.argmin(np.where(level != 0, se / level, np.inf)))
    return 0.0, int(len(channels)), float(err.dof[channels][best])


def rescale_mdb(mdb: float, joint: float, rank: float, dof: float, alpha_from: float, alpha_to: float,
                power: float = 0.8) -> float:
    """`minimum_detectable_bias` at level `alpha_to` from its value `mdb` at `alpha_from`, with the
    `mdb_shape` of its job: ``mdb sqrt(lambda(alpha_to) / lambda(alpha_from))`` for the joint test
    (the non-centrality solves power = `power`), the ratio of ``t_isf(level/2) + t_ppf(power)`` at the
    channels' Šidák levels otherwise (exact for the channel of the smallest MDB)."""
    if not (math.isfinite(mdb) and mdb > 0 and rank >= 1):
        return mdb
    rank = int(rank)
    if joint:
        return mdb * math.sqrt(detectable_noncentrality(float(alpha_to), float(power), rank, float(dof))
                               / detectable_noncentrality(float(alpha_from), float(power), rank, float(dof)))

    def shift(alpha):
        return stats.t.isf(sidak_level(alpha, rank) / 2, dof) + stats.t.ppf(power, dof)
    return mdb * float(shift(alpha_to) / shift(alpha_from))
