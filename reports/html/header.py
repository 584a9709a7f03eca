"""The report's header: the run in one line and its verdicts in another.

`verdict_line` counts the run's jobs by verdict, one item per count (``150 jobs · 0 failed · 4 biased,
all known biases · 12 not testable``); a new kind of verdict is one more item there.
"""

from __future__ import annotations

from markupsafe import Markup

from metrics.verdict import REASONS, job_verdict
from reports.html.calibration import unbiased_by_construction
from reports.html.templates import render

SUBJECT_CHARS = 90  # the commit's subject line, cut at a word to fit the header


def verdict_line(results) -> list[dict]:
    """The run's verdicts as ``[{"text", "cls"}]`` (`metrics.verdict.job_verdict` of each job): jobs, failed
    (broken images among them), biased (and whether every biased job is a known bias: a strategy not
    unbiased by construction, `reports.html.calibration`), no bias detected, and not testable by reason."""
    rows = [r for _, r in results.iterrows()]
    verdicts = [job_verdict(r) for r in rows]
    broken = sum(v.kind == "broken" for v in verdicts)
    failed = sum(v.kind == "failed" for v in verdicts) + broken
    biased = [r for r, v in zip(rows, verdicts) if v.kind == "biased"]
    unexpected = [r for r in biased if unbiased_by_construction(str(r["strategy"]), str(r["scene"]))]
    reasons = {reason: sum(v.reason == reason for v in verdicts) for reason in REASONS}
    held = {reason: n for reason, n in reasons.items() if n}
    items = [{"text": f"{len(rows)} job{'s' if len(rows) != 1 else ''}", "cls": ""},
             {"text": f"{failed} failed" + (f" ({broken} broken: NaN/Inf pixels)" if broken else ""),
              "cls": "bad" if failed else "good"}]
    if not biased:
        items.append({"text": "0 biased", "cls": "good"})
    elif unexpected:
        items.append({"text": f"{len(biased)} biased, {len(unexpected)} unbiased by construction", "cls": "bad"})
    else:
        items.append({"text": f"{len(biased)} biased, all known biases", "cls": ""})
    items.append({"text": f"{sum(v.kind == 'unbiased' for v in verdicts)} no bias detected", "cls": ""})
    items.append({"text": f"{sum(held.values())} not testable"
                          + (" (" + ", ".join(f"{reason} {n}" for reason, n in held.items()) + ")" if held else ""),
                  "cls": "dim"})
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
