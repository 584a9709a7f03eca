"""The report's header: the run in one line and its verdicts in another.

`verdict_line` counts the run's jobs by verdict, one item per count (``150 jobs · 0 failed · 4 biased,
all known biases · 12 not testable``); a new kind of verdict is one more item there.
"""

from __future__ import annotations

import math

from markupsafe import Markup

from metrics.bias import SKEWNESS_MAX
from reports.html.calibration import unbiased_by_construction
from reports.html.templates import render

SUBJECT_CHARS = 90  # the commit's subject line, cut at a word to fit the header


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def not_testable(row) -> bool:
    """A job the bias test holds back: its variance not finite, or its image-mean error too skewed."""
    if _number(row.get("variance_finite")) == 0:
        return True
    detected = _number(row.get("bias_detected"))
    return math.isnan(detected) and _number(row.get("bias_skewness")) > SKEWNESS_MAX


def verdict_line(results) -> list[dict]:
    """The run's verdicts as ``[{"text", "cls"}]``: jobs, failed, biased (and whether every biased job is a
    known bias: a strategy not unbiased by construction, `reports.html.calibration`), not testable."""
    rows = [r for _, r in results.iterrows()]
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = len(rows) - len(ok)
    biased = [r for r in ok if _number(r.get("bias_detected")) == 1]
    unexpected = [r for r in biased if unbiased_by_construction(str(r["strategy"]), str(r["scene"]))]
    held = sum(not_testable(r) for r in ok)
    items = [{"text": f"{len(rows)} job{'s' if len(rows) != 1 else ''}", "cls": ""},
             {"text": f"{failed} failed", "cls": "bad" if failed else "good"}]
    if not biased:
        items.append({"text": "0 biased", "cls": "good"})
    elif unexpected:
        items.append({"text": f"{len(biased)} biased, {len(unexpected)} unbiased by construction", "cls": "bad"})
    else:
        items.append({"text": f"{len(biased)} biased, all known biases", "cls": ""})
    items.append({"text": f"{held} not testable", "cls": "dim"})
    return items


def subject_line(subject: str, limit: int = SUBJECT_CHARS) -> str:
    """A commit's subject line (never its body), cut at a word before ``limit`` characters."""
    text = subject.split("\n")[0]
    if len(text) <= limit:
        return text
    return text[:limit].rsplit(" ", 1)[0].rstrip(",;:(") + "…"


def header(ctx) -> Markup:
    """The header of `reports.site.build_page`: the verdict line, then run, suite, commit and machine."""
    commit = str(ctx.run.get("git_commit") or "")
    subject = ctx.subjects.get(commit, "")
    return render("header.html", run=ctx.run, verdicts=verdict_line(ctx.results), commit=commit,
                  subject=subject_line(subject), full_subject=subject, baseline_id=ctx.baseline_id,
                  machine=ctx.run.get("machine") or {})
