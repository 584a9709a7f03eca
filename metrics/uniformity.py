"""Variance uniformity: how evenly a job's noise is spread over its lit pixels.

The per-pixel relative variance is the squared coefficient of variation of one
sample,

    relvar = var × spp / mean²

(``var`` is the variance of the pixel's mean, so ``var × spp`` is the variance
of one sample). It does not depend on spp or on the image's brightness, so two
strategies, scenes or profiles compare directly. A perfectly importance-sampled
pixel has relvar 0 (King et al. 2013: "for flat surfaces this results in
perfect importance sampling"); a pixel where the sampling density falls far
below the integrand has a large one. The median says how noisy a typical pixel
is, p99 and the maximum how heavy the tail is (axis MIS: "the denominator can
never become small which ensures more uniform variance").

*Lit* pixel-channels are the ones the camera sees whose mean is at least
``LIT_FRACTION`` of the channel's largest mean: a pixel deep in a shadow has a
mean near 0 and a relvar that says nothing about the strategy.
"""

from __future__ import annotations

import math

import numpy as np

LIT_FRACTION = 1e-3
UNIFORMITY_NAMES = ("relvar_median", "relvar_p99", "relvar_max")


def lit_channels(mean: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The lit pixel-channels, (H, W, 3) bool: seen, positive and >= ``LIT_FRACTION`` of the channel's top."""
    mean = np.asarray(mean, dtype=np.float64)
    seen = np.asarray(mask, dtype=bool)[..., None] & np.isfinite(mean)
    top = np.max(np.where(seen, mean, 0.0), axis=(0, 1))
    return seen & (mean > 0) & (mean >= LIT_FRACTION * top)


def relative_variance(mean: np.ndarray, var: np.ndarray, spp: int) -> np.ndarray:
    """``var × spp / mean²`` of every pixel-channel, (H, W, 3) (inf or NaN where the mean is 0).

    Parameters
    ----------
    mean, var : (H, W, 3) arrays
        The estimate and the variance of its mean.
    spp : int
        Samples per pixel.
    """
    mean = np.asarray(mean, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(var, dtype=np.float64) * spp / (mean * mean)


def uniformity(mean: np.ndarray, var: np.ndarray, mask: np.ndarray, spp: int) -> dict[str, float]:
    """Median, 99th percentile and maximum of `relative_variance` over the `lit_channels`.

    Returns
    -------
    dict
        ``relvar_median``, ``relvar_p99``, ``relvar_max``; NaN when no pixel is lit
        or the variance is undefined (one sample).
    """
    r = relative_variance(mean, var, spp)[lit_channels(mean, mask)]
    if r.size == 0 or spp < 2 or not np.all(np.isfinite(r)):
        return dict.fromkeys(UNIFORMITY_NAMES, math.nan)
    median, p99 = np.percentile(r, [50.0, 99.0])
    return {"relvar_median": float(median), "relvar_p99": float(p99), "relvar_max": float(r.max())}
