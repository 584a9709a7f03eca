"""The report's first picture: the talk's Figure 1 from the run's own jobs (`reports.figure1`).

A run holds Figure 1 when, for one scene, implementation, resolution and seed, it has an ok job for
each of the four panels (`reports.figure1.PANELS`: profile, strategy, spp), as the suites' ``figure1-*``
groups give. The picture is a PNG in the site (``data/figure1-<n>.png``), the ratios a line beneath.
"""

from __future__ import annotations

from markupsafe import Markup

from reports.figure1 import PANELS, figure_png, ratios
from reports.html import missing
from reports.html.templates import render

MAX_FIGURES = 2
KEY = ["scene", "impl", "res", "seed"]


def figure1_jobs(results) -> list[dict]:
    """Each complete set of panels in ``results``: ``{panel letter: result row}``, in the run's order."""
    if not len(results):
        return []
    jobs = results[results["status"] == "ok"].copy()
    jobs["res"] = [str(p.get("resolution")) if isinstance(p, dict) else "" for p in jobs.get("params", [None] * len(jobs))]
    sets = {}
    for p in PANELS:
        match = jobs[(jobs["profile"] == p.profile) & (jobs["strategy"] == p.strategy) & (jobs["spp"] == p.spp)]
        for _, row in match.iterrows():
            sets.setdefault(tuple(str(row[k]) for k in KEY), {}).setdefault(p.letter, row)
    return [s for s in sets.values() if len(s) == len(PANELS)]


def figure1_section(ctx) -> Markup:
    """The section builder of `reports.site.SECTIONS`: up to `MAX_FIGURES` Figure 1s of the run."""
    found = figure1_jobs(ctx.results)
    if not found:
        return missing("Not in this run (suite groups figure1-axis and figure1-weight: smoke, claims).")
    figures = []
    for n, rows in enumerate(found[:MAX_FIGURES]):
        images = {k: ctx.images(row) for k, row in rows.items()}
        spp = {k: int(row["spp"]) for k, row in rows.items()}
        measured = ratios(images, spp)
        a = rows["a"]
        h, w = images["a"].mask.shape
        title = f"{a['scene']}, {w}×{h}, seed {a['seed']}, {a['impl']}"
        name = f"data/figure1-{n}.png"
        ctx.scripts[name] = figure_png(images, spp, measured, title)
        figures.append({"src": name, "title": title, "ratios": [r.text() for r in measured]})
    return render("figure1.html", figures=figures)
