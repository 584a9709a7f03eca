"""The regressions section (every statistical test against the baseline) and the benchmarks section."""

from __future__ import annotations

from reports.html import esc, fmt, table
from reports.regression import Comparison


def _change_row(c) -> str:
    cls = "regression" if c.regression else "improvement" if c.improvement else ""
    verdict = "regression" if c.regression else "improvement" if c.improvement else "no significant change"
    ratio = c.new / c.old if c.old not in (0, 0.0) else float("nan")
    cells = [esc(c.quantity), esc(c.subject), f'<td class="num">{fmt(c.old, 4)}</td>', f'<td class="num">{fmt(c.new, 4)}</td>',
             f'<td class="num">{fmt(ratio, 3)}</td>', esc(c.test), f'<td class="num">{fmt(c.statistic, 3)}</td>',
             f'<td class="num">{fmt(c.p, 3)}</td>', esc(verdict)]
    return f'<tr class="{cls}">' + "".join(x if x.startswith("<td") else f"<td>{x}</td>" for x in cells) + "</tr>"


def _changes_table(changes) -> str:
    head = "".join(f"<th>{h}</th>" for h in ["quantity", "job / benchmark", "baseline", "this run", "ratio", "test",
                                              "statistic", "p", "verdict"])
    return f'<table class="changes"><thead><tr>{head}</tr></thead><tbody>{"".join(map(_change_row, changes))}</tbody></table>'


def banner(comparison: Comparison | None, baseline: str | None) -> str:
    """One line at the top of the page: regressions found, none, or no baseline."""
    if comparison is None:
        return '<div class="banner">No baseline run: nothing to compare against.</div>' if baseline is None else ""
    n = len(comparison.regressions)
    if n:
        return (f'<div class="banner bad" id="regression-banner">{n} regression{"s" * (n != 1)} against baseline '
                f'{esc(baseline)} — <a href="#regressions">details</a></div>')
    return (f'<div class="banner good" id="regression-banner">No regression against baseline {esc(baseline)} '
            f'({len(comparison.changes)} tests, family-wise α = {comparison.alpha:g}).</div>')


def regressions_section(comparison: Comparison | None, baseline: str | None) -> str:
    """Significant changes first (red: worse, green: better), then every test made, folded."""
    if comparison is None:
        return '<p class="missing">No baseline run given (use --baseline RUN_ID or --baseline previous).</p>'
    sig = [c for c in comparison.changes if c.significant]
    intro = (f"<p>Baseline <b>{esc(baseline)}</b>. {len(comparison.changes)} tests, Šidák-corrected to a family-wise "
             f"false-positive rate α = {comparison.alpha:g} (each test at p &lt; {comparison.alpha_each:.3g}). "
             "Variance: paired t-test on per-pixel log variance ratios; bias: z-test on the image-mean change; "
             "error: Wilcoxon signed-rank on per-pixel relMSE terms; throughput: Mann–Whitney on benchmark rounds.</p>")
    body = _changes_table(sorted(sig, key=lambda c: (not c.regression, c.p))) if sig else \
        '<p class="good">No significant change.</p>'
    return intro + body + f"<details><summary>All {len(comparison.changes)} tests</summary>{_changes_table(comparison.changes)}</details>"


def benchmarks_section(files: list, comparison: Comparison | None) -> str:
    """The latest pytest-benchmark file's results, beside the previous file's, with the speed tests."""
    if not files:
        return '<p class="missing">No benchmark results (run <code>make bench</code>; files go to .benchmarks/).</p>'
    path, doc = files[-1]
    prev = {b["fullname"]: b["stats"] for b in files[-2][1]["benchmarks"]} if len(files) > 1 else {}
    tests = {c.subject: c for c in (comparison.changes if comparison else []) if c.quantity == "throughput"}
    rows = []
    for b in doc["benchmarks"]:
        s, p, c = b["stats"], prev.get(b["fullname"], {}), tests.get(b["fullname"])
        cls = "bad" if c and c.regression else "good" if c and c.improvement else ""
        rows.append([f'<td class="mono">{esc(b["fullname"])}</td>', f'<td class="num">{fmt(s.get("median"))}</td>',
                     f'<td class="num">{fmt(s.get("iqr"))}</td>', f'<td class="num">{fmt(s.get("rounds"))}</td>',
                     f'<td class="num">{fmt(p.get("median"))}</td>',
                     f'<td class="num {cls}">{fmt(c.p) if c else "—"}</td>'])
    info = doc.get("commit_info", {}) or {}
    meta = (f'<p class="meta">{esc(path.name)} · {esc(doc.get("datetime"))} · commit {esc(str(info.get("id", ""))[:10])} '
            f'{esc(info.get("branch", ""))}' + (f" · compared with {esc(files[-2][0].name)}" if len(files) > 1 else "") + "</p>")
    return meta + table(["benchmark", "median s", "IQR s", "rounds", "previous median s", "p (speed change)"], rows)
