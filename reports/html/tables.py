"""The report's tables: metrics per scene × strategy, at a glance, the hard cases, the peers, JSON summaries."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from markupsafe import Markup

from metrics.verdict import REASONS, job_verdict
from reports.html.format import fmt, value
from reports.html.templates import render


@dataclass(frozen=True)
class Column:
    """A column of the metrics table.

    ``metric`` is the store's metric name; ``best`` says which entry is marked ★ (``min``, ``max``,
    ``absmin`` or None); ``cell`` how it is shown: ``num``, ``interval`` (``bias_ci_low`` to
    ``bias_ci_high``), ``verdict`` (biased / no / not testable), ``finite`` (the variance verdict)
    or ``nonfinite`` (``nan_count + inf_count``).
    """

    header: str
    metric: str
    best: str | None = None
    cell: str = "num"


# The metrics table's columns after impl, strategy, spp; adding a metric is one line here.
METRIC_COLUMNS = [
    Column("variance", "variance_mean", "min"),
    Column("bias", "bias", "absmin"),
    Column("bias CI", "bias_ci_low", cell="interval"),
    Column("p (Šidák)", "bias_p_sidak"),
    Column("p (run, Holm)", "bias_p_run"),
    Column("bias?", "bias_detected", cell="verdict"),
    Column("MDB (relative)", "bias_mdb"),
    Column("MDB (run level)", "bias_mdb_run"),
    Column("variance", "variance_finite", cell="finite"),
    Column("relvar median", "relvar_median"), Column("relvar p99", "relvar_p99"), Column("relvar max", "relvar_max"),
    Column("relMSE", "relmse", "min"),
    Column("SSIM", "ssim", "max"),
    Column("FLIP", "flip", "min"),
    Column("TTUV (var·s)", "ttuv", "min"),
    Column("rays/s", "probe_rays_per_s", "max"),
    Column("NaN/Inf", "nan_count", cell="nonfinite"),
]
UNBIASED_ONLY = ("variance_mean", "ttuv")  # low variance from a biased estimator is no merit


def biased(row) -> bool:
    """True when the row's bias test detected a bias."""
    v = value(row, "bias_detected")
    return math.isfinite(v) and v > 0


def best_value(rows, name, how) -> float | None:
    """The best finite ``name`` among the ok ``rows`` (``min``, ``max``, ``absmin``; biased rows and
    rows of infinite variance excluded for `UNBIASED_ONLY`); None if there is none or ``how`` is None."""
    vals = [value(r, name) for r in rows if r["status"] == "ok"
            and not (name in UNBIASED_ONLY and (biased(r) or value(r, "variance_finite") == 0))]
    vals = [v for v in vals if math.isfinite(v)]
    if not vals or how is None:
        return None
    return {"min": min, "max": max, "absmin": lambda v: min(v, key=abs)}[how](vals)


def nonfinite(row) -> int:
    """The row's count of NaN and Inf pixel-channels."""
    return int(sum(v for v in (value(row, "nan_count"), value(row, "inf_count")) if math.isfinite(v)))


def metrics_table(rows: list) -> Markup:
    """Scene × strategy metrics for the grid's rows; the best entry of each column marked ★."""
    best = {c.metric: best_value(rows, c.metric, c.best) for c in METRIC_COLUMNS}
    return render("metrics_table.html", rows=rows, columns=METRIC_COLUMNS, best=best, nonfinite=nonfinite)


def stability_status(r, nan: float, inf: float) -> str:
    """pass: finite and no detected bias; refused: the implementation declined with a message naming
    the limit (an InputError); FAIL: it returned NaN/Inf or a detected bias; error: it crashed."""
    if r["status"] != "ok":
        return "refused" if str(r.get("error") or "").startswith("InputError") else "error"
    if nan > 0 or inf > 0 or bool(r.get("bias_detected") == 1):
        return "FAIL"
    return "pass (warning)" if r.get("warnings") else "pass"


def stability_case(r) -> dict:
    """One row of the hard-case table: the job, its case name, status and note."""
    params = r.get("params") if isinstance(r.get("params"), dict) else {}
    source = r["profile"] if isinstance(r.get("profile"), str) else r.get("medium")
    nan, inf = value(r, "nan_count"), value(r, "inf_count")
    return {"row": r, "case": params.get("case") or f"{r['scene']} · {source}", "nan": nan, "inf": inf,
            "status": stability_status(r, nan, inf), "note": r.get("error") or "; ".join(r.get("warnings") or [])}


def stability_table(jobs) -> Markup:
    """The hard cases: case, implementation, error against exact, NaN count, status (issue 7)."""
    return render("stability_table.html", cases=[stability_case(r) for _, r in jobs.iterrows()])


def peers_table(rows_by_scene: dict) -> Markup:
    """Peer strategies beside the talk's own, per scene: bias (CI, significance), variance, TTUV, plus
    one sentence for every detected bias."""
    scenes = [(scene, profile, [r for r in rows if r["status"] == "ok"], best_value(rows, "ttuv", "min"))
              for (scene, profile), rows in rows_by_scene.items()]
    deviations = [(scene, profile, r) for scene, profile, rows, _ in scenes for r in rows if biased(r)]
    return render("peers_table.html", scenes=scenes, deviations=deviations)


def untestable_by_reason(rows) -> dict[str, list[str]]:
    """The rows not testable for bias, by reason (`metrics.verdict.REASONS`, in that order), as
    ``impl · strategy`` names with the remedy of each."""
    out = {}
    for r in rows:
        v = job_verdict(r)
        if v.reason:
            out.setdefault(v.reason, []).append(f"{r['impl']} · {r['strategy']} ({v.remedy})")
    return {reason: out[reason] for reason in REASONS if reason in out}


def glance_row(index: int, title: str, rows: list) -> dict:
    """One grid at a glance: its most efficient unbiased row (lowest TTUV), the gain over the least
    efficient unbiased one, the rows with a detected bias (run-level verdict), those not testable by
    reason with what would make each testable, and the failed rows (broken images among them)."""
    ok = [r for r in rows if r["status"] == "ok"]
    broken = [f"{r['impl']} · {r['strategy']}: {job_verdict(r).text}" for r in ok if job_verdict(r).kind == "broken"]
    fair = [r for r in ok if not biased(r) and math.isfinite(value(r, "ttuv")) and value(r, "ttuv") > 0]
    best = min(fair, key=lambda r: value(r, "ttuv")) if fair else None
    worst = max(fair, key=lambda r: value(r, "ttuv")) if fair else None
    untestable = untestable_by_reason(ok)
    return {"index": index, "title": title, "best": best, "ok": len(ok),
            "failed": len(rows) - len(ok) + len(broken), "broken": broken,
            "gain": value(worst, "ttuv") / value(best, "ttuv") if fair else None,
            "biased": [f"{r['impl']} · {r['strategy']}" for r in ok if biased(r)],
            "untestable": untestable, "untestable_count": sum(len(v) for v in untestable.values())}


def summary_table(grids: list[tuple[int, str, list]]) -> Markup:
    """At a glance, one line per grid ``(index, title, rows)`` (see `glance_row`)."""
    return render("summary_table.html", grids=[glance_row(*g) for g in grids])


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


def json_cell(v, column: bool = True) -> dict:
    """A JSON value as a table cell ``{text, cls, title}``: numbers (right-aligned in a ``column``),
    text, lists and objects as compact JSON; long text is cut at 120 characters, the whole of it in
    the cell's tooltip."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return {"text": fmt(v, 4), "cls": "num" if column else "mono", "title": None}
    text = ("" if v is None else str(v)) if _scalar(v) else json.dumps(v, default=str)
    cls = None if _scalar(v) else "mono"
    if len(text) <= 120:
        return {"text": text, "cls": cls, "title": None}
    return {"text": text[:117] + "…", "cls": "mono", "title": text}


def _records(items) -> dict:
    cols = list(dict.fromkeys(k for _, d in items for k in d))
    named = items[0][0] is not None
    return {"headers": (["name"] if named else []) + cols,
            "rows": [([{"text": str(name), "cls": None, "title": None}] if named else []) +
                     [json_cell(d.get(c, "")) for c in cols] for name, d in items]}


def json_summary(doc, depth: int = 0) -> Markup:
    """Any JSON summary as tables: scalars (and short lists) as key/value rows, a dict of dicts or a
    list of dicts as one table with a row per entry, other nesting as sub-sections; else as text."""
    if isinstance(doc, list) and doc and all(isinstance(d, dict) for d in doc):
        return render("json_summary.html", records=_records([(None, d) for d in doc]))
    if not isinstance(doc, dict) or depth > 2:
        return render("json_summary.html", text=json.dumps(doc, indent=2, default=str))
    flat = {k: v for k, v in doc.items() if _scalar(v) or (isinstance(v, list) and all(_scalar(x) for x in v))}
    parts = []
    for key, v in doc.items():
        if key in flat:
            continue
        if isinstance(v, dict) and v and all(isinstance(d, dict) for d in v.values()):
            parts.append((key, render("json_summary.html", records=_records(list(v.items())))))
        else:
            parts.append((key, json_summary(v, depth + 1)))
    pairs = [({"text": str(k), "cls": None, "title": None}, json_cell(v, column=False)) for k, v in flat.items()]
    return render("json_summary.html", pairs=pairs, parts=parts)
