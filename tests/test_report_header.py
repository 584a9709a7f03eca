"""The report's header: the verdict line (`reports.html.header.verdict_line`) and the commit's subject."""

from __future__ import annotations

import math

import pandas as pd

from reports.html.header import subject_line, verdict_line


def job(strategy="mis-uniform/mis/all", scene="sphere", status="ok", detected=0.0, finite=1.0, skewness=0.01):
    return {"strategy": strategy, "scene": scene, "status": status, "bias_detected": detected,
            "variance_finite": finite, "bias_skewness": skewness}


def texts(rows) -> list[str]:
    return [item["text"] for item in verdict_line(pd.DataFrame(rows))]


def test_the_verdict_line_counts_jobs_failures_biases_and_the_untestable():
    """Five jobs: one failed, two biased by known biases (axis normal on the corner, a peer), one with an
    infinite variance and one too skewed to test (no p-value): every count lands in its item."""
    rows = [job(), job(status="failed", detected=math.nan),
            job("normal/mis/all", "corner", detected=1.0), job("cycles-2.8", "slab", detected=1.0),
            job("normal/mis/all", "sphere", detected=math.nan, finite=0.0),
            job("uniform-disk", "plane", detected=math.nan, skewness=0.4)]
    assert texts(rows) == ["6 jobs", "1 failed", "2 biased, all known biases", "1 no bias detected",
                           "2 not testable (skewed 1, variance not finite 1)"]


def test_a_bias_on_a_job_unbiased_by_construction_is_named_and_red():
    """Axis MIS flagged on the sphere is no known bias: the line says so, in the class ``bad``."""
    items = verdict_line(pd.DataFrame([job(detected=1.0), job("normal/mis/all", "corner", detected=1.0)]))
    assert items[2] == {"text": "2 biased, 1 unbiased by construction", "cls": "bad"}
    assert texts([job()]) == ["1 job", "0 failed", "0 biased", "1 no bias detected", "0 not testable"]


def test_the_subject_line_is_the_first_line_cut_at_a_word():
    """The body never shows; a long subject is cut at a word before the limit, with an ellipsis."""
    assert subject_line("Fix the cache\n\nA long body.") == "Fix the cache"
    long = "Fast path: the hit faces' normals gathered in a short compiled loop of their own and carried on"
    cut = subject_line(long, limit=40)
    assert cut == "Fast path: the hit faces' normals…" and len(cut) <= 41
