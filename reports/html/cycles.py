"""The report's "Blender Cycles" section (issue 28, docs/cycles.md): real Cycles against the exact value
of its own profile, beside our model of it and the model with one step corrected.

Per scene × profile of the run's Cycles jobs (impl ``cycles``), the same cell's fast-path jobs:

- the image mean over the exact value, per channel, with its standard error (`metrics.bias.image_error`),
  pooled over the cell's seeds, and the jobs' verdicts against the exact value counted over the seeds;
- Cycles against our model ``cycles-5.0``, the model's image taken as a noisy reference
  (`metrics.job.bias_metrics`: the harness's bias test and MDB), Holm over the section's cells, so
  "agree" is the family-wise statement the issue asks for;
- the step of Cycles' algorithm that makes it differ from the exact value, read from the corrected
  models: ``cycles-5.0-area`` corrects step 1 (Burley's radial density used as an area density),
  ``cycles-5.0-area-cut`` step 2 besides (a channel's pdf counted beyond its Rm).

A plot first: Cycles and the models over the exact value, per scene and profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from metrics.bias import image_error
from metrics.job import bias_metrics
from metrics.verdict import job_verdict
from reports.html import missing
from reports.html.templates import render
from reports.plots import ratios_svg
from suites.store import holm

CYCLES = "cycles"
MODEL = "cycles-5.0"
STEP_1 = "cycles-5.0-area"
STEPS_1_2 = "cycles-5.0-area-cut"
SHOWN = (MODEL, STEP_1, STEPS_1_2)
SCENE_ORDER = ("plane", "slab-thin", "slab", "slab-thick", "corner", "sphere")  # the issue's, by how far light goes
CAUSES = {STEP_1: "step 1: Burley's radial density 2πr R(r) used as an area density",
          STEPS_1_2: "steps 1 and 2: the radial density, and a channel's pdf counted beyond its Rm"}


@dataclass
class Ratio:
    """A job's image mean over the exact value, per channel (NaN where the exact image is 0)."""

    value: np.ndarray
    stderr: np.ndarray

    def text(self) -> str:
        """``1.72 ± 0.009``, or one per channel (R G B) when the channels differ."""
        cells = [f"{v:.4g} ± {s:.2g}" if math.isfinite(v) else "—" for v, s in zip(self.value, self.stderr)]
        return cells[0] if len(set(cells)) == 1 else " · ".join(f"{c} {t}" for c, t in zip("RGB", cells))


def exact_ratio(images, spp: int) -> Ratio | None:
    """The image mean over the exact value per channel, and its standard error; None without a reference."""
    if images is None or images.ref is None:
        return None
    err = image_error(images.mean, images.var, images.ref, images.mask, spp, batches=images.batches)
    if err is None:
        return None
    level = np.where(err.ref_level > 0, err.ref_level, np.nan)
    return Ratio((err.d + err.ref_level) / level, np.sqrt(np.diag(err.cov)) / level)


def against_model(cycles_images, cycles_spp: int, model_images) -> dict:
    """Cycles tested against the model's image as a noisy reference: the bias test's p-value and MDB.
    Cycles' error comes from its batch means (its blue-noise sampler correlates the pixels of one
    render, docs/cycles.md), the model's from its per-pixel variance (independent pixels)."""
    result = SimpleNamespace(mean=cycles_images.mean, var=cycles_images.var, spp=cycles_spp,
                             batches=cycles_images.batches)
    mask = cycles_images.mask & model_images.mask
    return bias_metrics(result, model_images.mean, mask, ref_var=model_images.var)


def pooled(images: list):
    """The mean of independent renders of one cell (its seeds, of equal spp): mean, variance of the mean,
    common mask and every render's batch means side by side (None unless all have them); None for no render."""
    if not images:
        return None
    k = len(images)
    batches = [i.batches for i in images]
    return SimpleNamespace(mean=sum(i.mean for i in images) / k, var=sum(i.var for i in images) / k**2,
                           mask=np.logical_and.reduce([i.mask for i in images]), ref=images[0].ref,
                           batches=None if any(b is None for b in batches) else np.concatenate(batches, axis=2))


def seed_verdicts(jobs: list) -> dict:
    """Over a cell's seeds: ``kind`` (biased when more than half of the tested seeds are; unbiased when
    fewer; untested when none is tested) and ``text`` (the counts; broken seeds named)."""
    verdicts = [job_verdict(j) for j in jobs]
    kinds = [v.kind for v in verdicts]
    tested = [k for k in kinds if k in ("biased", "unbiased")]
    biased = tested.count("biased")
    kind = "untested" if not tested else "biased" if 2 * biased > len(tested) else "unbiased"
    mdb = [float(j.get("bias_mdb_run")) for j, v in zip(jobs, verdicts) if v.kind == "unbiased"]
    text = f"biased in {biased} of {len(jobs)} seeds" if kind == "biased" else (
        f"no bias in {tested.count('unbiased')} of {len(jobs)} seeds" + (f" (MDB ≤ {max(mdb):.2%})" if mdb else "")
        if kind == "unbiased" else f"not testable in {len(jobs)} seeds: {verdicts[0].text}")
    broken = [v.text for v in verdicts if v.kind == "broken"]
    if broken:
        text += f"; {len(broken)} broken ({broken[0]}), left out of the pooled mean"
    return {"kind": kind, "text": text, "cls": {"biased": "bad", "unbiased": "good"}.get(kind, "dim")}


def pooled_jobs(ctx, jobs: list):
    """`pooled` images of the jobs that are not broken (NaN or Inf pixels), each read once with its
    batch means, and their total spp."""
    sound = [j for j in jobs if job_verdict(j).kind != "broken"]
    return pooled([ctx.images(j, batches=True) for j in sound]), sum(int(j["spp"]) for j in sound)


def cell_jobs(results, scene, profile, seeds) -> dict:
    """The fast-path jobs of a Cycles cell (same scene, profile and seeds), by strategy: per seed the
    job of highest spp."""
    ok = results[(results["status"] == "ok") & (results["impl"] != CYCLES) & (results["scene"] == scene)
                 & (results["profile"] == profile) & results["seed"].isin(seeds)]
    return {s: [g.sort_values("spp").iloc[-1] for _, g in by.groupby("seed")] for s, by in ok.groupby("strategy")}


def cause(kinds: dict) -> str:
    """The step that makes Cycles differ from the exact value: the first corrected model that is not biased."""
    if kinds.get(CYCLES) != "biased":
        return "—"
    if kinds.get(MODEL) != "biased":
        return "our model is not biased at its spp: not explained"
    for strategy in (STEP_1, STEPS_1_2):
        if kinds.get(strategy) == "unbiased":
            return CAUSES[strategy]
    return "no corrected model of this run is unbiased: not explained"


def cycles_rows(ctx) -> list[dict]:
    """One row per scene × profile of the run's Cycles jobs, pooled over their seeds: ratios, verdicts
    over the seeds, the test against the model and the cause."""
    results = ctx.results
    jobs = results[(results["impl"] == CYCLES) & (results["status"] == "ok")]
    order = {s: i for i, s in enumerate(SCENE_ORDER)}
    rows = []
    for (scene, profile), cell in sorted(jobs.groupby(["scene", "profile"]),
                                         key=lambda kv: (order.get(kv[0][0], len(order)), kv[0])):
        cell = [j for _, j in cell.sort_values("seed").iterrows()]
        peers = cell_jobs(results, scene, profile, [j["seed"] for j in cell])
        images, spp = pooled_jobs(ctx, cell)
        row = {"scene": scene, "profile": profile, "spp": int(cell[0]["spp"]), "seeds": len(cell),
               "ratios": {CYCLES: exact_ratio(images, spp)}, "verdicts": {CYCLES: seed_verdicts(cell)},
               "peers": peers, "model_p": math.nan, "model_mdb": math.nan}
        model = None
        for strategy, peer in peers.items():
            peer_images, peer_spp = pooled_jobs(ctx, peer)
            row["ratios"][strategy] = exact_ratio(peer_images, peer_spp)
            row["verdicts"][strategy] = seed_verdicts(peer)
            model = peer_images if strategy == MODEL else model
        if images is not None and model is not None:
            test = against_model(images, spp, model)
            row["model_p"], row["model_mdb"] = test.get("bias_p_sidak", math.nan), test.get("bias_mdb", math.nan)
        row["cause"] = cause({k: v["kind"] for k, v in row["verdicts"].items()})
        rows.append(row)
    p = np.array([r["model_p"] for r in rows])
    tested = np.isfinite(p)
    adjusted = np.full(len(rows), np.nan)
    adjusted[tested] = holm(p[tested]) if tested.any() else []
    for r, a in zip(rows, adjusted):
        r["model_p_holm"] = a
        r["agree"] = None if math.isnan(a) else bool(a >= ctx.alpha)
    return rows


def ratio_plot(rows, profile: str):
    """Cycles and the models over the exact value per scene, for one profile (first channel with light)."""
    rows = [r for r in rows if r["profile"] == profile]
    series = []
    for name in (CYCLES,) + SHOWN:
        points = [(r["scene"], r["ratios"].get(name)) for r in rows]
        points = [(s, q) for s, q in points if q is not None and np.isfinite(q.value).any()]
        first = [(s, q.value[np.isfinite(q.value)][0], q.stderr[np.isfinite(q.value)][0]) for s, q in points]
        if first:
            series.append({"label": "Cycles" if name == CYCLES else name, "points": first})
    return ratios_svg([r["scene"] for r in rows], series, "image mean / exact value") if series else None


def cycles_section(ctx):
    """The section's HTML; a line saying it is not in this run when the run has no Cycles job."""
    rows = cycles_rows(ctx)
    if not rows:
        return missing("Not in this run (suite cycles, or any suite with implementation cycles).")
    profiles = sorted({r["profile"] for r in rows})
    plots = [{"profile": p, "svg": ratio_plot(rows, p)} for p in profiles]
    return render("cycles.html", rows=rows, plots=[p for p in plots if p["svg"]], shown=SHOWN, alpha=ctx.alpha)
