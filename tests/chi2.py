"""Pearson chi-square goodness of fit, in the manner of Mitsuba 3's `chi2.py`.

Expected counts come from integrating the density over each bin (never from
the CDF that the warp inverts); bins with fewer than 5 expected samples are
pooled together; the p-value is compared with a Šidák-corrected level
(`metrics.sidak.sidak_level`).
"""

from __future__ import annotations

import numpy as np
from scipy import integrate, stats

MIN_EXPECTED = 5.0


def binned_probabilities(density, edges) -> np.ndarray:
    """Integral of a 1-D `density` over each bin, with adaptive quadrature."""
    return np.array([integrate.quad(density, a, b, epsabs=1e-14, epsrel=1e-12, limit=200)[0]
                     for a, b in zip(edges[:-1], edges[1:])])


def chi2_pvalue(observed, expected) -> float:
    """p-value of Pearson's statistic after pooling the bins with expected < 5."""
    observed = np.asarray(observed, dtype=np.float64).ravel()
    expected = np.asarray(expected, dtype=np.float64).ravel()
    order = np.argsort(expected)
    observed, expected = observed[order], expected[order]
    small = expected < MIN_EXPECTED
    pooled_obs, pooled_exp = observed[small].sum(), expected[small].sum()
    observed, expected = observed[~small], expected[~small]
    if pooled_exp > 0:
        observed, expected = np.append(observed, pooled_obs), np.append(expected, pooled_exp)
    statistic = np.sum((observed - expected) ** 2 / expected)
    return float(stats.chi2.sf(statistic, df=len(expected) - 1))
