"""The performance section: each benchmark series judged against the noise between sessions
(`reports.perf_history`) with its trend, and what the suite's runs cost (`reports.run_timing`)."""

from __future__ import annotations

import math

from markupsafe import Markup

from reports.html.templates import render
from reports.perf_history import PerfEntry, Rule, judge_sessions
from reports.perf_series import history_docs
from reports.run_timing import run_times, suite_groups

WIDTH, HEIGHT, PAD = 120, 26, 3
SHOWN = ("regression", "slower", "faster", "no history")


def sparkline(values: list[float], level: float = math.nan, threshold: float = math.nan) -> dict:
    """Geometry of a small log-scale trend (oldest left): the polyline, the last point and the band
    ``level · exp(±threshold)`` that a session must leave to count, all in SVG pixel units."""
    pts = [(i, math.log(v)) for i, v in enumerate(values) if v > 0 and math.isfinite(v)]
    band = [level * math.exp(-threshold), level * math.exp(threshold)] if math.isfinite(level * threshold) else []
    ys = [y for _, y in pts] + [math.log(b) for b in band]
    if not pts:
        return {"width": WIDTH, "height": HEIGHT, "points": "", "last": None, "band": None}
    lo, hi = min(ys), max(ys)
    hi = hi if hi > lo else lo + 1e-9
    n = max(len(values) - 1, 1)

    def xy(i, y):
        return (PAD + (WIDTH - 2 * PAD) * i / n, HEIGHT - PAD - (HEIGHT - 2 * PAD) * (y - lo) / (hi - lo))

    line = [xy(i, y) for i, y in pts]
    top, bottom = (xy(0, math.log(band[1]))[1], xy(0, math.log(band[0]))[1]) if band else (None, None)
    return {"width": WIDTH, "height": HEIGHT, "points": " ".join(f"{x:.1f},{y:.1f}" for x, y in line),
            "last": line[-1], "band": (top, bottom - top) if band else None}


def _row(e: PerfEntry) -> dict:
    latest = e.values[-1] if e.values else math.nan
    return {"subject": e.subject, "rule": e.rule, "verdict": e.verdict, "fails": e.fails, "can_fail": e.can_fail,
            "level": e.level, "latest": latest, "change": e.change, "threshold": math.expm1(e.threshold)
            if math.isfinite(e.threshold) else math.nan, "text": e.text, "sessions": len(e.values),
            "spark": sparkline(e.values, e.level, e.threshold)}


def _cost_rows(history: list[tuple[dict, dict]]) -> list[dict]:
    """One row per group (and the whole run): its latest wall time, job time and trend over the runs."""
    names = list(dict.fromkeys(g for _, t in history for g in t["groups"]))
    rows = [{"group": "whole run", "jobs": None, "wall": [t["wall_s"] for _, t in history], "job_s": math.nan}]
    for g in names:
        per = [t["groups"].get(g, {}) for _, t in history]
        rows.append({"group": g, "jobs": per[-1].get("jobs"), "wall": [p.get("wall_s", math.nan) for p in per],
                     "job_s": per[-1].get("job_s", math.nan)})
    for r in rows:
        r["latest"] = r["wall"][-1] if r["wall"] else math.nan
        r["spark"] = sparkline(r["wall"])
    return rows


def performance_section(entries: list[PerfEntry], rule: Rule, sessions: int,
                        run_costs: list[tuple[dict, dict]]) -> Markup:
    """The section's HTML.

    Parameters
    ----------
    entries : list of PerfEntry
        `reports.perf_history.judge_sessions` of the benchmark sessions.
    rule : Rule
        The rule they were judged by (stated on the page).
    sessions : int
        How many benchmark sessions were found.
    run_costs : list of (run, times)
        Oldest first: each run of the suite and its `reports.run_timing.run_times`.
    """
    rows = [_row(e) for e in entries]
    flagged = sorted((r for r in rows if r["verdict"] in SHOWN[:3] or
                      r["verdict"] == "no history" and abs(r["change"]) > rule.min_effect),
                     key=lambda r: (not r["fails"], SHOWN.index(r["verdict"]), r["rule"] != "calibrated"))
    return render("performance.html", rule=rule, sessions=sessions, flagged=flagged, rows=rows,
                  failing=sum(r["fails"] for r in rows), costs=_cost_rows(run_costs),
                  runs=[str(run.get("started_at") or run["run_id"]) for run, _ in run_costs])


def performance(ctx) -> Markup:
    """The section from a `reports.html.context.ReportContext`: its benchmark files, its suite's history
    and its ``perf_rule``."""
    rule = ctx.perf_rule
    docs = history_docs(ctx.bench_files)
    groups = suite_groups(ctx.run["suite"])
    costs = [(run, run_times(run, results, groups)) for run, results in ctx.history if len(results)]
    return performance_section(judge_sessions(docs, rule), rule, len(docs), costs)
