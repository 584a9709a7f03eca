"""What changed since the baseline run, each change judged by a statistical test.

Every matched job (same ``job_key`` in both runs, both ``ok``) is tested for a
change in variance, in bias and in error: the correctness of a run, which fails
the night at once. Timings are not tested here: the rounds of one benchmark
session are not independent samples of the machine's speed, so
`reports.perf_history` judges them against the noise between sessions. The tests share one
family-wise false-positive rate ``alpha`` through a Šidák correction over the
number of tests made: a comparison of two runs that are statistically
identical flags something with probability at most ``alpha`` (1% by default).

A change is *significant* when its p-value is below the corrected level, and a
*regression* when it is significant and in the worse direction (variance,
|bias| or error up); a significant change the other way is an improvement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from reports.images import RELATIVE_EPS
from metrics.sidak import sidak_level


@dataclass
class Change:
    """One tested quantity of one job."""

    quantity: str   # variance | bias | mean | error | status | NaN/Inf
    subject: str    # the job's label
    test: str       # the test's name
    old: float
    new: float
    statistic: float
    p: float
    worse: bool     # the new value is worse than the old one
    significant: bool = False
    statistical: bool = True  # False: a deterministic check (a job now failing, new NaN/Inf), p is 0 or 1

    @property
    def regression(self) -> bool:
        return self.significant and self.worse

    @property
    def improvement(self) -> bool:
        return self.significant and not self.worse


@dataclass
class Comparison:
    """All tests of one comparison, with the Šidák-corrected per-test level ``alpha_each``."""

    changes: list[Change]
    alpha: float
    alpha_each: float

    @property
    def regressions(self) -> list[Change]:
        return [c for c in self.changes if c.regression]


def sidak(changes: list[Change], alpha: float = 0.01) -> Comparison:
    """Mark each change significant at the Šidák level (`metrics.sidak.sidak_level`) over the ``m``
    statistical tests (deterministic checks have p = 0 or 1 and do not count in ``m``)."""
    m = sum(c.statistical for c in changes)
    alpha_each = sidak_level(alpha, m)
    for c in changes:
        c.significant = bool(c.p < alpha_each)
    return Comparison(changes=changes, alpha=alpha, alpha_each=alpha_each)


def variance_change(var_old, var_new, mask) -> tuple[float, float, float, float]:
    """Test whether the per-pixel variance changed between two renders of the same job.

    The statistic is the ratio of image-mean variances ``F = mean(var_new) / mean(var_old)``.
    Its p-value comes from a paired t-test on the per-pixel log ratio
    ``log(var_new / var_old)`` (averaged over channels, which share samples): pixels are
    independent, and under the null the log ratio of two exchangeable estimates is symmetric
    about 0 whatever the per-pixel variance. A classical F test with ``spp - 1`` degrees of
    freedom per pixel assumes normal samples; Monte Carlo samples are heavy-tailed, and it
    would flag identical estimators far more often than its stated level.

    Returns ``(old, new, t, p)``.
    """
    both = mask & np.all(var_old > 0, axis=-1) & np.all(var_new > 0, axis=-1)
    old, new = float(var_old[mask].mean()), float(var_new[mask].mean())
    d = np.log(var_new[both] / var_old[both]).mean(axis=-1)
    if d.size < 2 or np.all(d == d[0]):
        return old, new, 0.0, 1.0 if d.size == 0 or d[0] == 0 else 0.0
    t, p = stats.ttest_1samp(d, 0.0)
    return old, new, float(t), float(p)


def bias_change(mean_old, var_old, mean_new, var_new, mask, ref=None) -> tuple[float, float, float, float]:
    """z-test of a change in the image-mean value (the bias against ``ref``, when given).

    ``z = sum_i (m_new_i - m_old_i) / sqrt(sum_i (s_new_i^2 + s_old_i^2))`` over masked pixels,
    with ``m_i`` the channel mean and ``s_i`` the mean of the channels' standard errors (an upper
    bound on the channel mean's standard error, since channels share samples): the test is
    conservative. Returns ``(old, new, z, p)`` with old/new the mean bias (or mean value).
    """
    base = 0.0 if ref is None else ref
    b_old = (mean_old - base)[mask].mean(axis=-1)
    b_new = (mean_new - base)[mask].mean(axis=-1)
    s2 = np.sqrt(var_old[mask]).mean(axis=-1) ** 2 + np.sqrt(var_new[mask]).mean(axis=-1) ** 2
    diff = float((b_new - b_old).sum())
    se = math.sqrt(float(s2.sum()))
    if se == 0:
        return float(b_old.mean()), float(b_new.mean()), 0.0, 1.0 if diff == 0 else 0.0
    z = diff / se
    return float(b_old.mean()), float(b_new.mean()), z, float(2 * stats.norm.sf(abs(z)))


def error_change(mean_old, mean_new, ref, mask, eps: float = RELATIVE_EPS) -> tuple[float, float, float, float]:
    """Wilcoxon signed-rank test on the per-pixel change of squared relative error (SPEC §6 relMSE terms).

    Under the null the new and old errors of a pixel are exchangeable, so their difference is
    symmetric about 0 and the signed-rank test is exact. Returns ``(relMSE old, relMSE new, W, p)``.
    """
    e_old = ((mean_old - ref) ** 2 / (ref * ref + eps))[mask].mean(axis=-1)
    e_new = ((mean_new - ref) ** 2 / (ref * ref + eps))[mask].mean(axis=-1)
    d = e_new - e_old
    if np.count_nonzero(d) < 2:
        return float(e_old.mean()), float(e_new.mean()), 0.0, 1.0
    w, p = stats.wilcoxon(d, zero_method="wilcox")
    return float(e_old.mean()), float(e_new.mean()), float(w), float(p)


def job_label(row) -> str:
    """A job's identity in words: scene · profile (or medium) · impl · strategy · spp."""
    material = row["profile"] if isinstance(row.get("profile"), str) else f"medium {row.get('medium')}"
    return f"{row['scene']} · {material} · {row['impl']} · {row['strategy']} · {int(row['spp'])} spp"


def job_changes(old_row, new_row, load) -> list[Change]:
    """The variance, bias and error tests of one job present in both runs.

    ``load(row)`` returns the row's `reports.images.JobImages`. The error test needs a
    reference; the variance and bias tests need finite variances (``spp >= 2``), the error test only
    finite means.
    """
    a, b = load(old_row), load(new_row)
    label = job_label(new_row)
    out = []
    finite_a = np.isfinite(a.mean).all(axis=-1) & np.isfinite(a.var).all(axis=-1)
    finite_b = np.isfinite(b.mean).all(axis=-1) & np.isfinite(b.var).all(axis=-1)
    bad_a, bad_b = int((a.mask & ~finite_a).sum()), int((b.mask & ~finite_b).sum())
    if bad_b > bad_a:
        out.append(Change("NaN/Inf", label, "pixels with NaN or Inf (count)", bad_a, bad_b, math.nan,
                          0.0, worse=True, statistical=False))
    seen = a.mask & b.mask & np.isfinite(a.mean).all(axis=-1) & np.isfinite(b.mean).all(axis=-1)
    mask = seen & finite_a & finite_b  # one sample per pixel: no variance, so no variance or bias test
    if int(new_row["spp"]) >= 2 and mask.any():
        o, n, t, p = variance_change(a.var, b.var, mask)
        out.append(Change("variance", label, "paired t on log variance ratio", o, n, t, p, worse=n > o))
    if mask.any():
        o, n, z, p = bias_change(a.mean, a.var, b.mean, b.var, mask, a.ref)
        out.append(Change("bias" if a.ref is not None else "mean", label, "z-test", o, n, z, p,
                          worse=abs(n) > abs(o) if a.ref is not None else True))
    if a.ref is not None and seen.any():
        o, n, w, p = error_change(a.mean, b.mean, a.ref, seen)
        out.append(Change("error", label, "Wilcoxon signed-rank on relMSE terms", o, n, w, p, worse=n > o))
    return out


def compare_results(old, new, load) -> list[Change]:
    """Tests of every job with the same ``job_key`` in both results tables and ``ok`` in both, plus a
    deterministic regression for every job that was ``ok`` and now failed."""
    ok_old = old[(old["status"] == "ok") & old["image_path"].notna()].set_index("job_key")
    out = []
    for _, row in new[new["status"] != "ok"].iterrows():
        if row["job_key"] in ok_old.index:
            out.append(Change("status", job_label(row), f"ok → failed: {row['error']}", 1.0, 0.0, math.nan, 0.0,
                              worse=True, statistical=False))
    for _, row in new[(new["status"] == "ok") & new["image_path"].notna()].iterrows():
        if row["job_key"] in ok_old.index:
            base = ok_old.loc[row["job_key"]].copy()
            base["job_key"] = row["job_key"]
            out.extend(job_changes(base, row, load))
    return out
