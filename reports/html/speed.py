"""Speed against error: RMSE against wall time per scene (convergence series), and TTUV bars.

A convergence series is the jobs of one identity (scene, profile, impl, strategy,
seed) at several spp. For an unbiased estimator RMSE ∝ t^(-1/2), so each curve
is summarised by ``RMSE·√t`` (lower is better: the RMSE reached in one second)
and by its fitted log-log slope (−0.5 when the error is all variance; flatter
when a bias floor shows).
"""

from __future__ import annotations

import math

import numpy as np
from markupsafe import Markup

from reports.html.format import value
from reports.html.tables import biased
from reports.html.templates import render
from reports.plots import bars_svg, colour, loglog_svg


def convergence_series(jobs) -> list[dict]:
    """The curves of one scene: ``{"label", "x" (seconds), "y" (rmse), "spp"}`` with at least two spp."""
    out = []
    ok = jobs[(jobs["status"] == "ok")]
    for (impl, strategy), g in ok.groupby(["impl", "strategy"], sort=True):
        g = g[g["seed"] == g["seed"].min()].sort_values("spp")
        pts = [(value(r, "seconds"), value(r, "rmse"), int(r["spp"])) for _, r in g.iterrows()]
        pts = [p for p in pts if p[0] > 0 and p[1] > 0 and math.isfinite(p[0]) and math.isfinite(p[1])]
        if len({p[2] for p in pts}) >= 2:
            out.append({"label": f"{impl} · {strategy}", "x": [p[0] for p in pts], "y": [p[1] for p in pts],
                        "notes": [f", {p[2]} spp" for p in pts], "spp": [p[2] for p in pts]})
    return out


def efficiency(series: dict) -> tuple[float, float]:
    """``(median of RMSE·√t, log-log slope of RMSE against t)`` of one curve."""
    x, y = np.asarray(series["x"]), np.asarray(series["y"])
    slope = float(np.polyfit(np.log(x), np.log(y), 1)[0]) if len(x) >= 2 and np.ptp(np.log(x)) > 0 else math.nan
    return float(np.median(y * np.sqrt(x))), slope


def scene_speed(scene: str, profile: str, jobs, grid_rows: list) -> dict:
    """One scene's curves (with their colours and efficiencies) and its TTUV bars."""
    series = convergence_series(jobs)
    ok_rows = [r for r in grid_rows if r["status"] == "ok"]
    labels = sorted({s["label"] for s in series} | {f"{r['impl']} · {r['strategy']}" for r in ok_rows})
    palette = {label: colour(i) for i, label in enumerate(labels)}
    for s in series:
        s["colour"] = palette[s["label"]]
    eff = [efficiency(s) for s in series]
    out = {"title": f"{scene} · {profile}", "rows": [(s, *e) for s, e in zip(series, eff)],
           "best": min((e[0] for e in eff), default=None), "curves": None, "bars": None}
    if series:
        out["curves"] = loglog_svg(series, "wall time (s)", "RMSE")
    if ok_rows:
        out["bars"] = bars_svg([f"{r['impl']} · {r['strategy']}{' (biased)' if biased(r) else ''}" for r in ok_rows],
                               [value(r, "ttuv") for r in ok_rows],
                               [palette[f"{r['impl']} · {r['strategy']}"] for r in ok_rows], "TTUV = mean variance × seconds")
    return out


def speed_section(groups: list[tuple[tuple[str, str], object, list]]) -> Markup:
    """One figure per scene (curves + TTUV bars) and a table of each curve's efficiency; empty when no
    scene has either."""
    scenes = [scene_speed(scene, profile, jobs, rows) for (scene, profile), jobs, rows in groups]
    return render("speed.html", scenes=[s for s in scenes if s["curves"] or s["bars"]])
