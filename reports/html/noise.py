"""The report's "Where the noise comes from" section (issue 17): finite or infinite variance, and why.

Per scene × profile × strategy (the job of highest spp): the variance verdict
with its evidence (Hill's tail index and interval, metrics/variance_verdict.py),
the largest single sample relative to its pixel's mean, and, where the
implementation reports it, the smallest axis denominator sum_a pi_a |a.n|
reached against the talk's bound (three orthonormal axes: sum_a |a.n| >= 1, so
the denominator is at least min_a pi_a: 1/3 for uniform axes, 1/4 for pbrt's
split, 0 for axis `normal`). And one plot per scene of variance × spp against
spp over the convergence series: flat for a finite variance, jumping where a
rare huge sample lands for an infinite one.
"""

from __future__ import annotations

import math

import numpy as np
from markupsafe import Markup

from reference.strategy import Strategy
from reports.html.templates import render
from reports.plots import colour, loglog_svg

VERDICT = {1.0: "finite", 0.0: "infinite"}
KEY = ["scene", "profile", "impl", "strategy"]


def verdict_text(value: float) -> str:
    """finite / infinite / unknown for a ``variance_finite`` value."""
    return VERDICT.get(value, "unknown")


def denominator_bound(strategy: str) -> float:
    """The talk's lower bound on sum_a pi_a |a.n|: min_a pi_a (NaN for strategies without axis MIS)."""
    try:
        s = Strategy.parse(strategy)
    except Exception:  # noqa: BLE001 - not a SPEC §3 strategy
        return math.nan
    return math.nan if s.peer is not None or s.baseline or s.point_cloud else float(np.min(s.axis_pmf))


def noise_rows(results) -> list[dict]:
    """One row per scene × profile × impl × strategy: its highest-spp job's variance evidence."""
    ok = results[(results["status"] == "ok") & results["profile"].notna()]
    rows = []
    for key, group in ok.sort_values("spp").groupby(KEY, sort=True):
        job = group.iloc[-1]
        rows.append(dict(zip(KEY, key), spp=int(job["spp"]), verdict=verdict_text(job.get("variance_finite")),
                         tail_index=job.get("tail_index"), tail_low=job.get("tail_index_low"),
                         tail_high=job.get("tail_index_high"), max_ratio=job.get("max_sample_ratio"),
                         min_denominator=job.get("min_denominator"), bound=denominator_bound(key[3])))
    return rows


def convergence_plots(results) -> list[dict]:
    """Per scene, variance × spp against spp for every series with at least three spp."""
    ok = results[(results["status"] == "ok") & results["variance_mean"].notna()]
    plots = []
    for scene, jobs in ok.groupby("scene", sort=True):
        series = []
        for (profile, impl, strategy), s in jobs.sort_values("spp").groupby(["profile", "impl", "strategy"]):
            if s["spp"].nunique() >= 3:
                series.append({"label": f"{impl} · {strategy} · {profile}", "x": s["spp"].tolist(),
                               "y": (s["variance_mean"] * s["spp"]).tolist(), "colour": colour(len(series))})
        if series:
            plots.append({"scene": scene, "svg": loglog_svg(series, "spp", "variance × spp")})
    return plots


def noise_section(results) -> Markup | None:
    """The section's HTML, or None when no job carries variance evidence."""
    rows = [r for r in noise_rows(results) if r["tail_index"] is not None and not math.isnan(r["tail_index"])]
    if not rows:
        return None
    return render("noise.html", rows=rows, plots=convergence_plots(results))
