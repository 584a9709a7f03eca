"""Is a job's per-sample variance finite? Hill's tail index on its largest samples (docs/statistics.md).

The evidence is the image's largest single samples (bssrdf_api.tail). For a
tail ``P(X > x) ~ x^-alpha`` the variance is finite only for ``alpha > 2``.
Hill's estimator on the ``k`` largest of ``N`` samples,
``alpha = k / sum_{j<k} log(X_(j) / X_(k))`` (Hill 1975), has for a Pareto
tail ``2 k alpha / alpha_hat ~ chi^2(2k)`` exactly, which gives its interval;
``k`` is a fixed share of the samples (the tail, not the body).

Verdict (1 finite, 0 infinite, NaN unknown):

- finite: the 99% interval's lower end is above 2;
- infinite: otherwise, when the estimate is below `INFINITE_BELOW` (2.5);
- unknown: otherwise, or fewer than `MIN_TAIL` tail samples.

The cut-off sits between the two cases the harness meets: weights
``1/|a.n|`` on a smooth surface have index exactly 2 (``P(|a.n| < e) ~ e^2``:
a log-divergent variance), which Hill reads as 2.0-2.4 at k ~ 150 (its slowly
varying part biases it up); bounded weights (axis MIS) read 10 and more. A
tail of index between 2 and 2.5 (finite variance, infinite fourth moment) may
read infinite: there the variance estimate converges too slowly for the bias
test anyway. Measured rates: tests/test_variance_verdict.py.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

TAIL_SHARE = 1e-3   # k = this share of the image's samples
MIN_TAIL = 32       # fewer tail samples: unknown
LEVEL = 0.99        # two-sided level of the tail index interval
INFINITE_BELOW = 2.5  # an estimate below this, not shown above 2, reads infinite
INDEX_MAX = 1000.0    # indices above are reported as this: a bounded tail (nearly equal largest samples)


def tail_index(tail: np.ndarray, samples: int, level: float = LEVEL) -> tuple[float, float, float, int]:
    """Hill's tail index of the ``k`` largest samples with its exact Pareto interval.

    Parameters
    ----------
    tail : (m,) array
        The image's largest samples, descending (bssrdf_api.tail).
    samples : int
        How many samples the image holds (masked pixels × spp): ``k = TAIL_SHARE · samples``.

    Returns
    -------
    (alpha, low, high, k)
        NaN with k = 0 when the tail is too short.
    """
    tail = np.asarray(tail, dtype=np.float64)
    k = min(int(samples * TAIL_SHARE), len(tail) - 1)
    if k < MIN_TAIL or not tail[k] > 0:
        return math.nan, math.nan, math.nan, 0
    spread = float(np.sum(np.log(tail[:k] / tail[k])))
    alpha = k / spread if spread > 0 else math.inf  # equal largest samples: bounded
    lo, hi = stats.chi2.ppf([0.5 - level / 2, 0.5 + level / 2], 2 * k) / (2 * k)
    return min(alpha, INDEX_MAX), min(alpha * lo, INDEX_MAX), min(alpha * hi, INDEX_MAX), k


def verdict(alpha: float, low: float) -> float:
    """1.0 finite (``low > 2``), 0.0 infinite (``alpha < INFINITE_BELOW``), NaN unknown."""
    if math.isnan(alpha):
        return math.nan
    if low > 2.0:
        return 1.0
    return 0.0 if alpha < INFINITE_BELOW else math.nan
