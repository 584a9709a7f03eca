"""History: trend plots of a suite's runs (oldest left) and the list of those runs."""

from __future__ import annotations

import math

import numpy as np

from markupsafe import Markup

from reports.html.format import value
from reports.html.grid import groups, select_rows
from reports.html.templates import render
from reports.plots import colour, trend_svg

TRENDS = [("relmse", "relMSE"), ("ttuv", "TTUV (var·s)"), ("probe_rays_per_s", "probe rays/s")]


def _geomean(values) -> float:
    v = [x for x in values if x > 0 and math.isfinite(x)]
    return float(np.exp(np.mean(np.log(v)))) if v else math.nan


def run_rows(history: list[tuple[dict, object]]) -> list[list]:
    """Per run, the ok rows its grids show (`select_rows` of each grid), chosen once for every trend."""
    return [[r for _, jobs in groups(results) for r in select_rows(jobs) if r["status"] == "ok"]
            if len(results) else [] for _, results in history]


def trend_series(rows: list[list], metric: str) -> list[dict]:
    """Per (impl, strategy), the geometric mean over scenes of ``metric`` in each run (`run_rows`)."""
    per = {}
    for i, run in enumerate(rows):
        vals = {}
        for r in run:
            vals.setdefault(f"{r['impl']} · {r['strategy']}", []).append(value(r, metric))
        for label, v in vals.items():
            per.setdefault(label, ([], []))
            per[label][0].append(i)
            per[label][1].append(_geomean(v))
    return [{"label": label, "x": xs, "y": ys, "colour": colour(k)} for k, (label, (xs, ys)) in enumerate(sorted(per.items()))]


def history_section(history: list[tuple[dict, object]], subjects: dict) -> Markup:
    """Trend plots over the runs and a table of them; ``subjects`` maps a commit to its git subject line."""
    names = [str(run.get("started_at") or run["run_id"]) for run, _ in history]
    rows = run_rows(history)
    plots = []
    for metric, label in TRENDS:
        series = trend_series(rows, metric)
        if any(s["x"] for s in series):
            plots.append((label, trend_svg(series, names, label)))
    runs = [(run, int((results["status"] != "ok").sum()) if len(results) else 0, len(results))
            for run, results in reversed(history)]
    return render("history.html", plots=plots, legend=trend_series(rows, TRENDS[0][0]), runs=runs,
                  subjects=subjects)
