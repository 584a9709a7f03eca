"""The report's "Calibration" section: are the bias test's p-values uniform on unbiased jobs? (issue 11)

Over the jobs of a run whose strategy is unbiased by construction (axis MIS:
every face is reachable; not a peer; axis `normal` and the uniform-disk
baseline only on the flat scenes, whose every face is perpendicular to it),
per spp: the share of ``bias_p_sidak`` below 0.01 and 0.05 with Clopper-Pearson
99% intervals, a KS test of uniformity, the spread of ``bias / bias_stderr``
(1 when the interval has its true width) and the run-level alarms; and a QQ
plot of the p-values against uniform with the 99% pointwise band of the order
statistics (Beta(i, n + 1 - i)).
"""

from __future__ import annotations

import numpy as np
from markupsafe import Markup
from scipy import stats

from reference.strategy import Strategy
from reports.html.templates import render
from reports.plots import colour, figure, styled, svg

LEVEL = 0.99  # level of the binomial intervals and of the QQ band
FLAT_SCENES = ("plane", "slab", "slab-thin", "slab-thick")  # built-in scenes whose faces all face the normal axis


def unbiased_by_construction(strategy: str, scene: str | None = None) -> bool:
    """Axis MIS with a SPEC §3 estimator: unbiased everywhere; axis `normal` and the uniform disk
    (probes along the normal) on `FLAT_SCENES`; peers and the point cloud never (they may not be)."""
    try:
        s = Strategy.parse(strategy)
    except Exception:  # noqa: BLE001 - a volpath or plug-in strategy: not ours to vouch for
        return False
    if s.biased_by_construction:  # a peer, the point cloud
        return False
    return (not s.baseline and s.axis != "normal") or scene in FLAT_SCENES


def share(count: int, n: int, level: float = LEVEL) -> dict:
    """``count / n`` with its Clopper-Pearson interval."""
    ci = stats.binomtest(count, n).proportion_ci(level)
    return {"count": count, "share": count / n, "low": ci.low, "high": ci.high}


def null_jobs(results):
    """The jobs unbiased by construction that have a p-value."""
    unbiased = np.array([unbiased_by_construction(s, sc) for s, sc in zip(results["strategy"], results["scene"])],
                        dtype=bool)
    return results[unbiased & results["bias_p_sidak"].notna().to_numpy()]


def calibration_rows(results) -> list[dict]:
    """One row per spp over `null_jobs`."""
    jobs = null_jobs(results)
    rows = []
    for spp, group in jobs.groupby("spp"):
        p = group["bias_p_sidak"].to_numpy()
        z = (group["bias"] / group["bias_stderr"]).to_numpy() if "bias_stderr" in group else np.array([])
        z = z[np.isfinite(z)]
        rows.append({"spp": int(spp), "jobs": len(p), "below_01": share(int(np.sum(p < 0.01)), len(p)),
                     "below_05": share(int(np.sum(p < 0.05)), len(p)), "ks_p": float(stats.kstest(p, "uniform").pvalue),
                     "z_spread": float(np.std(z)) if z.size > 1 else float("nan"),
                     "alarms": int(np.nansum(group["bias_detected"] == 1.0))})
    return rows


@styled
def qq_svg(results) -> Markup:
    """Sorted p-values against uniform quantiles, one series per spp, with the 99% band."""
    jobs = null_jobs(results)
    fig = figure(3.1)
    ax = fig.add_subplot(xlabel="uniform quantile", ylabel="p-value (sorted)", xlim=(0, 1), ylim=(0, 1))
    n = len(jobs)
    if n:
        i = np.arange(1, n + 1)
        lo, hi = stats.beta.ppf([(1 - LEVEL) / 2, (1 + LEVEL) / 2], i[:, None], n + 1 - i[:, None]).T
        ax.fill_between(i / (n + 1), lo, hi, color="0.85", label=f"{LEVEL:.0%} band (all jobs)")
    for k, (spp, group) in enumerate(jobs.groupby("spp")):
        p = np.sort(group["bias_p_sidak"].to_numpy())
        ax.plot(np.arange(1, len(p) + 1) / (len(p) + 1), p, lw=1.2, color=colour(k), label=f"{spp} spp")
    ax.plot([0, 1], [0, 1], color="0.3", lw=0.8, ls="--")
    ax.legend(loc="upper left")
    return svg(fig)


def calibration_section(results) -> Markup | None:
    """The section's HTML, or None when the run has no unbiased job with a p-value."""
    rows = calibration_rows(results)
    if not rows:
        return None
    return render("calibration.html", rows=rows, qq=qq_svg(results), level=LEVEL)
