"""The report's first section: the talk's claims, each with its computed verdict (`reports.claims`).

One card per claim: the verdict, one sentence, a small plot of its evidence (`evidence_plot`: a
claim's `reports.claims.Evidence`, one point per job pair with its interval, the threshold drawn),
and in a collapsed ``<details>`` the talk's words, what was measured, the full numbers and links to
the grids (``#scene-N``) of the jobs that show it. A claim added to `reports.claims.CLAIMS` gets all
of it from its `Verdict`. The truncation and tight-kernel sweeps are drawn as curves below the cards.
"""

from __future__ import annotations

import math
import re

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from markupsafe import Markup

from reports.claims import CONDITION, ERROR, FAILS, HOLDS, NOT_MEASURED, UNDECIDED, all_claims
from reports.html.grid import groups
from reports.html.templates import render
from reports.images import row_images
from reports.plots import STYLE, _log_ticks, colour, figure, styled, svg

VERDICT_CLASS = {HOLDS: "good", CONDITION: "", FAILS: "bad", UNDECIDED: "dim", NOT_MEASURED: "missing", ERROR: "bad"}
MAX_LINKS = 6
MAX_POINTS = 16  # points on a claim's plot; the details list them all


def summary(verdict) -> str:
    """The claim's one sentence: its own, else the first clause of its numbers."""
    return verdict.summary or verdict.numbers.split("; ")[0].rstrip(".") + "."


@styled
def evidence_plot(evidence) -> Markup | None:
    """A claim's `reports.claims.Evidence` as a small dot-and-interval plot: one row per point (the
    first `MAX_POINTS`), the threshold a dashed line; None when no point is finite. On a log axis a
    value at or below 0 is drawn at the axis' floor (a decade below the smallest positive value)."""
    points = [p for p in evidence.points[:MAX_POINTS] if all(math.isfinite(v) for v in p[1:])]
    if not points:
        return None
    fig = figure(0.55 + 0.17 * len(points))
    ax = fig.add_subplot(xscale="log" if evidence.log else "linear", xlabel=evidence.quantity)
    if evidence.log:
        _log_ticks(ax.xaxis)
    positive = [v for p in points for v in p[1:] if v > 0] + ([evidence.threshold] if evidence.threshold else [])
    floor = min(positive, default=1.0) / 10 if evidence.log else -math.inf
    tips = []
    for i, (label, value, low, high) in enumerate(points):
        v, lo, hi = (max(x, floor) for x in (value, low, high))
        ax.plot([lo, hi], [i, i], color=colour(0), lw=1.6, solid_capstyle="butt")
        tips.append(f"{label}: {value:.3g}" + (f" [{low:.3g}, {high:.3g}]" if low != high else ""))
    ax.plot([max(p[1], floor) for p in points], range(len(points)), "o", color=colour(0), ms=3.5, gid="points")
    if evidence.threshold is not None:
        ax.axvline(evidence.threshold, color=colour(3), lw=1, ls="--")
        ax.annotate(f"{evidence.threshold:g} ({evidence.better} is the claim)", (evidence.threshold, 1.0),
                    xycoords=("data", "axes fraction"), xytext=(3, -2), textcoords="offset points",
                    fontsize=7, va="top", color=colour(3))
    ax.set_yticks(range(len(points)), [p[0] for p in points], fontsize=7)
    ax.set_ylim(len(points) - 0.5, -0.5 - 0.6)
    ax.grid(False, axis="y")
    return svg(fig, {"points": tips})


def grid_anchors(results) -> dict[str, tuple[int, str]]:
    """Each job key's comparison grid: ``(index of #scene-N, title)``, as the report numbers them."""
    out = {}
    for i, (key, jobs) in enumerate(groups(results)):
        for job_key in jobs["job_key"]:
            out[job_key] = (i, " · ".join(k for k in key if k))
    return out


def _links(verdict, anchors) -> list[tuple[str, str]]:
    seen = {}
    for key in verdict.jobs:
        if key in anchors:
            i, title = anchors[key]
            seen.setdefault(i, title)
    return [(f"#scene-{i}", title) for i, title in list(seen.items())[:MAX_LINKS]]


def truncation_plot(series) -> Markup:
    """|truncation bias| against rm_k (with exp(-rm_k/2), a plane's loss far from edges) and against time per sample."""
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(8.4, 3.2), layout="constrained")
        left, right = fig.subplots(1, 2)
        ks = np.linspace(min(p["rm_k"] for s in series for p in s["points"]),
                         max(p["rm_k"] for s in series for p in s["points"]), 50)
        left.plot(ks, np.exp(-ks / 2), color="0.6", lw=1, ls="--", label="exp(−rm_k/2)")
        for s in series:
            ks = sorted({p["rm_k"] for p in s["points"]})
            bias = [max(abs(next(p["bias"] for p in s["points"] if p["rm_k"] == k)), 1e-12) for k in ks]
            times = [[p["time_per_sample"] * 1e6 for p in s["points"] if p["rm_k"] == k] for k in ks]
            line, = left.plot(ks, bias, marker="o", ms=3, label=s["label"])
            right.plot([np.median(t) for t in times], bias, color=line.get_color(), label=s["label"])
            right.plot([x for t in times for x in t], [b for t, b in zip(times, bias) for _ in t], "o", ms=3,
                       color=line.get_color())
            for k, t, b in zip(ks, times, bias):
                right.annotate(f"{k:g}", (np.median(t), b), fontsize=7, xytext=(3, 2), textcoords="offset points")
        for ax in (left, right):
            ax.set_yscale("log")
            ax.set_ylabel("|truncation bias| (relative)")
            ax.grid(True, color="0.9")
        left.axvline(12.46, color="0.3", lw=0.8)
        left.set_xlabel("rm_k (Rm = √(rm_k v))")
        right.set_xlabel("time per sample (µs; line: median over seeds)")
        left.legend(fontsize=7)
        return svg(fig)


def tight_plot(series) -> Markup:
    """Time per sample and median relative variance against v (log-log), one line per scene · impl."""
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(8.4, 3.2), layout="constrained")
        left, right = fig.subplots(1, 2)
        for s in series:
            pts = sorted(s["points"], key=lambda p: p["v"])
            v = [p["v"] for p in pts]
            left.plot(v, [p["time_per_sample"] * 1e6 for p in pts], marker="o", ms=3, label=s["label"])
            right.plot(v, [p["relvar_median"] if p["relvar_median"] > 0 else math.nan for p in pts],
                       marker="o", ms=3, label=s["label"])
        for ax in (left, right):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("v (mm²)")
            ax.axvline(0.01, color="0.3", lw=0.8)
            ax.grid(True, color="0.9")
        left.set_ylabel("time per sample (µs)")
        right.set_ylabel("median relative variance")
        left.legend(fontsize=7)
        return svg(fig)


PLOTS = {"truncation": ("The truncation multiplier: bias against speed", truncation_plot),
         "tight": ("Tight kernels: time per sample and variance against v", tight_plot)}


def claims_section(results, images, benchmarks=None) -> Markup:
    """The claims table and its plots for one run.

    Parameters
    ----------
    results : pandas.DataFrame
        The run's results, ``params`` parsed (`reports.site.normalise`).
    images : callable
        ``images(row) -> reports.images.JobImages``.
    benchmarks : list, optional
        `reports.benchmarks.load_benchmark_files` output (the ray share).
    """
    verdicts = all_claims(results, images, benchmarks)
    anchors = grid_anchors(results)
    plots = [(f"claims-{name}", title, draw(v.curves[name])) for v in verdicts
             for name, (title, draw) in PLOTS.items() if v.curves.get(name)]
    rows = [{"v": v, "cls": VERDICT_CLASS[v.verdict], "summary": summary(v),
             "plot": evidence_plot(v.evidence) if v.evidence else None,
             "links": [(f"#claims-{n}", "the curve below") for n in v.curves if n in PLOTS] + _links(v, anchors)}
            for v in verdicts]
    return render("claims.html", rows=rows, plots=plots)


def plain_text(markup: str) -> str:
    """The text of a claims section without tags (for tests and logs)."""
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", str(markup))).strip()


def claims_report(ctx) -> Markup:
    """The section builder of `reports.site.SECTIONS`: `claims_section` of the context's run."""
    return claims_section(ctx.results, lambda row: row_images(ctx.store_root, row), ctx.bench_files)
