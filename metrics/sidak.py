"""The Šidák correction: ``m`` independent tests held to a family-wise false-positive rate ``alpha``.

Each test at level ``1 - (1 - alpha)^(1/m)`` keeps the probability of any false positive
among the ``m`` at ``alpha`` (Šidák 1967: exact for independent tests, conservative for
positively dependent ones). Computed with ``log1p``/``expm1``, so tiny levels stay exact.
"""

from __future__ import annotations

import math

from scipy import stats


def sidak_level(alpha: float, tests: int) -> float:
    """The per-test level ``1 - (1 - alpha)^(1/tests)`` that holds ``tests`` tests to family-wise rate ``alpha``."""
    return -math.expm1(math.log1p(-alpha) / max(tests, 1))


def sidak_p(p_min: float, tests: int) -> float:
    """The family-wise p-value ``1 - (1 - p_min)^tests`` of the smallest of ``tests`` p-values."""
    return -math.expm1(tests * math.log1p(-p_min)) if p_min < 1 else 1.0


def sidak_z(alpha: float, tests: int) -> float:
    """The two-sided normal bound on ``|z|`` for ``tests`` z tests at family-wise rate ``alpha``."""
    return float(stats.norm.isf(sidak_level(alpha, tests) / 2))
