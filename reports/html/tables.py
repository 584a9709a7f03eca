"""The report's tables: metrics per scene × strategy, the hard cases, the peers, JSON summaries."""

from __future__ import annotations

import json
import math

from reports.html import esc, fmt, table

# (header, metric column, which entry is best: min / max / absmin / None)
METRIC_COLUMNS = [
    ("variance", "variance_mean", "min"),
    ("bias", "bias", "absmin"),
    ("relMSE", "relmse", "min"),
    ("SSIM", "ssim", "max"),
    ("TTUV (var·s)", "ttuv", "min"),
    ("rays/s", "probe_rays_per_s", "max"),
]


def value(row, name) -> float:
    """A metric of a result row as a float; NaN when absent."""
    try:
        v = float(row.get(name))
    except (TypeError, ValueError):
        return math.nan
    return v


UNBIASED_ONLY = ("variance_mean", "ttuv")  # low variance from a biased estimator is no merit


def biased(row) -> bool:
    """True when the row's bias test detected a bias."""
    v = value(row, "bias_detected")
    return math.isfinite(v) and v > 0


def _best(rows, name, how) -> float | None:
    vals = [value(r, name) for r in rows if r["status"] == "ok" and not (name in UNBIASED_ONLY and biased(r))]
    vals = [v for v in vals if math.isfinite(v)]
    if not vals or how is None:
        return None
    return {"min": min, "max": max, "absmin": lambda v: min(v, key=abs)}[how](vals)


def num(v, best=None, digits=3) -> str:
    """A right-aligned number cell, marked when it is the column's best."""
    cls = "num best" if best is not None and math.isfinite(v) and v == best else "num"
    return f'<td class="{cls}">{fmt(v, digits)}</td>'


def bias_cells(row) -> list[str]:
    """Bias with its confidence interval, its Šidák p-value, and whether it is detected."""
    lo, hi = value(row, "bias_ci_low"), value(row, "bias_ci_high")
    ci = f'<td class="num dim">[{fmt(lo)}, {fmt(hi)}]</td>' if math.isfinite(lo) else "<td>—</td>"
    det = row.get("bias_detected")
    detected = '<td>—</td>' if det is None or (isinstance(det, float) and math.isnan(det)) else (
        '<td class="bad">biased</td>' if bool(det) else '<td class="good">no</td>')
    return [ci, num(value(row, "bias_p_sidak")), detected]


def metrics_table(rows: list) -> str:
    """Scene × strategy metrics for the grid's rows; the best entry of each column marked ★."""
    best = {name: _best(rows, name, how) for _, name, how in METRIC_COLUMNS}
    headers = ["impl", "strategy", "spp", "variance", "bias", "bias CI", "p (Šidák)", "bias?", "relMSE", "SSIM",
               "TTUV (var·s)", "rays/s", "NaN/Inf"]
    body = []
    for r in rows:
        cells = [esc(r["impl"]), f'<td class="mono">{esc(r["strategy"])}</td>', num(value(r, "spp"), digits=6)]
        if r["status"] != "ok":
            cells.append(f'<td class="bad" colspan="{len(headers) - 3}">failed: {esc(r.get("error"))}</td>')
            body.append(cells)
            continue
        cells += [num(value(r, "variance_mean"), best["variance_mean"]), num(value(r, "bias"), best["bias"])]
        cells += bias_cells(r)
        cells += [num(value(r, n), best[n]) for n in ("relmse", "ssim", "ttuv", "probe_rays_per_s")]
        bad = sum(v for v in (value(r, "nan_count"), value(r, "inf_count")) if math.isfinite(v))
        cells.append(f'<td class="num{" bad" if bad else ""}">{int(bad)}</td>')
        body.append(cells)
    return table(headers, body, "metrics")


def stability_status(r, nan: float, inf: float) -> str:
    """pass: finite and no detected bias; refused: the implementation declined with a message naming
    the limit (an InputError); FAIL: it returned NaN/Inf or a detected bias; error: it crashed."""
    if r["status"] != "ok":
        return "refused" if str(r.get("error") or "").startswith("InputError") else "error"
    if nan > 0 or inf > 0 or bool(r.get("bias_detected") == 1):
        return "FAIL"
    return "pass (warning)" if r.get("warnings") else "pass"


def stability_table(jobs) -> str:
    """The hard cases: case, implementation, error against exact, NaN count, status (issue 7)."""
    headers = ["case", "impl", "strategy", "rmse", "relMSE", "bias", "bias CI", "p (Šidák)", "bias?", "NaN", "Inf",
               "status", "warnings / error"]
    body = []
    for _, r in jobs.iterrows():
        params = r.get("params") if isinstance(r.get("params"), dict) else {}
        source = r["profile"] if isinstance(r.get("profile"), str) else r.get("medium")
        case = params.get("case") or f"{r['scene']} · {source}"
        nan, inf = value(r, "nan_count"), value(r, "inf_count")
        status = stability_status(r, nan, inf)
        note = r.get("error") or "; ".join(r.get("warnings") or [])
        body.append([esc(case), esc(r["impl"]), f'<td class="mono">{esc(r["strategy"])}</td>', num(value(r, "rmse")),
                     num(value(r, "relmse")), num(value(r, "bias"))] + bias_cells(r) +
                    [f'<td class="num{" bad" if nan > 0 else ""}">{fmt(nan)}</td>',
                     f'<td class="num{" bad" if inf > 0 else ""}">{fmt(inf)}</td>',
                     f'<td class="{"good" if status in ("pass", "refused") else "bad"}">{esc(status)}</td>',
                     esc(note)])
    return table(headers, body, "stability")


def peers_table(rows_by_scene: dict) -> str:
    """Peer strategies beside the talk's own, per scene: bias (CI, significance), variance, TTUV, plus
    one sentence for every detected bias."""
    headers = ["scene", "profile", "impl", "strategy", "bias", "bias CI", "p (Šidák)", "bias?", "variance", "TTUV"]
    body, sentences = [], []
    for (scene, profile), rows in rows_by_scene.items():
        best_ttuv = _best(rows, "ttuv", "min")
        for r in rows:
            if r["status"] != "ok":
                continue
            body.append([esc(scene), esc(profile), esc(r["impl"]), f'<td class="mono">{esc(r["strategy"])}</td>',
                         num(value(r, "bias"))] + bias_cells(r) +
                        [num(value(r, "variance_mean")), num(value(r, "ttuv"), best_ttuv)])
            if bool(r.get("bias_detected")) and r.get("bias_detected") == r.get("bias_detected"):
                sentences.append(f"<li><b>{esc(r['strategy'])}</b> ({esc(r['impl'])}) on {esc(scene)} · {esc(profile)}: "
                                 f"bias {fmt(value(r, 'bias'))} [{fmt(value(r, 'bias_ci_low'))}, "
                                 f"{fmt(value(r, 'bias_ci_high'))}], p = {fmt(value(r, 'bias_p_sidak'))}.</li>")
    out = table(headers, body, "peers")
    if sentences:
        out += "<p>Measured deviations:</p><ul>" + "".join(sentences) + "</ul>"
    return out


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


def _cell(v, column: bool = True) -> str:
    """A JSON value as a table cell: numbers (right-aligned in a ``column``), text, lists and objects
    as compact JSON; long text is cut at 120 characters, the whole of it in the cell's tooltip."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return num(v, digits=4) if column else f'<td class="mono">{fmt(v, 4)}</td>'
    text = ("" if v is None else str(v)) if _scalar(v) else json.dumps(v, default=str)
    if len(text) <= 120:
        return esc(text) if _scalar(v) else f'<td class="mono">{esc(text)}</td>'
    return f'<td class="mono" title="{esc(text)}">{esc(text[:117])}…</td>'


def _records(items) -> str:
    cols = list(dict.fromkeys(k for _, d in items for k in d))
    lead = ["name"] if items[0][0] is not None else []
    return table(lead + cols, [([esc(name)] if lead else []) + [_cell(d.get(c, "")) for c in cols] for name, d in items])


def json_summary(doc, depth: int = 0) -> str:
    """Any JSON summary as tables: scalars (and short lists) as key/value rows, a dict of dicts or a
    list of dicts as one table with a row per entry, other nesting as sub-sections; else as text."""
    if isinstance(doc, list) and doc and all(isinstance(d, dict) for d in doc):
        return _records([(None, d) for d in doc])
    if not isinstance(doc, dict) or depth > 2:
        return f'<pre class="json">{esc(json.dumps(doc, indent=2, default=str))}</pre>'
    flat = {k: v for k, v in doc.items() if _scalar(v) or (isinstance(v, list) and all(_scalar(x) for x in v))}
    out = table(["key", "value"], [[esc(k), _cell(v, column=False)] for k, v in flat.items()]) if flat else ""
    for key, v in doc.items():
        if key in flat:
            continue
        if isinstance(v, dict) and v and all(isinstance(d, dict) for d in v.values()):
            out += f"<h4>{esc(key)}</h4>" + _records(list(v.items()))
        else:
            out += f"<h4>{esc(key)}</h4>" + json_summary(v, depth + 1)
    return out


def summary_table(grids: list[tuple[int, str, list]]) -> str:
    """At a glance, per grid: the most efficient unbiased row (lowest TTUV) and how much it gains over
    the least efficient unbiased one, the rows with a detected bias, and the failed rows."""
    body = []
    for index, title, rows in grids:
        ok = [r for r in rows if r["status"] == "ok"]
        fair = [r for r in ok if not biased(r) and math.isfinite(value(r, "ttuv")) and value(r, "ttuv") > 0]
        best = min(fair, key=lambda r: value(r, "ttuv")) if fair else None
        worst = max(fair, key=lambda r: value(r, "ttuv")) if fair else None
        bias = [f"{r['impl']} · {r['strategy']}" for r in ok if biased(r)]
        failed = len(rows) - len(ok)
        body.append([f'<a href="#scene-{index}">{esc(title)}</a>',
                     f'<td class="mono">{esc(best["impl"] + " · " + str(best["strategy"])) if best is not None else "—"}</td>',
                     num(value(best, "ttuv")) if best is not None else "<td>—</td>",
                     f'<td class="num">{fmt(value(worst, "ttuv") / value(best, "ttuv"))}×</td>' if best is not None else "<td>—</td>",
                     (f'<td><span class="bad">{len(bias)} of {len(ok)}</span> <small>{esc(", ".join(bias))}</small></td>'
                      if bias else '<td class="good">none</td>'),
                     f'<td class="num{" bad" if failed else ""}">{failed}</td>'])
    return table(["scene", "most efficient unbiased", "TTUV", "gain over least efficient", "biased (detected)",
                  "failed"], body, "summary")
