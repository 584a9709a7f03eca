"""The report's performance section (`reports.html.performance`): flagged series first, each with its
trend and the rule that flagged it, apart from the correctness regressions; what the runs cost."""

from __future__ import annotations

import math
import re

from reports.html.performance import performance_section, sparkline
from reports.perf_history import Rule, judge_sessions
from tests.test_perf_history import FAST, quiet, session

RUN = {"run_id": "r", "started_at": "2026-12-15T03:00:00"}


def costs(walls):
    return [({**RUN, "run_id": f"r{i}"}, {"wall_s": w, "groups": {"converged": {"jobs": 3, "wall_s": w / 2, "job_s": w}}})
            for i, w in enumerate(walls)]


def test_a_persistent_slowdown_is_shown_red_with_its_trend_and_rule():
    """Two sessions of a 30% costlier fast path: its calibrated series is the first row, marked as a
    regression, with an inline SVG trend whose last two points are above the six before, and the
    rule's words."""
    entries = judge_sessions(quiet(6) + [session(7, fast=1.3), session(8, fast=1.3)])
    html = str(performance_section(entries, Rule(), 8, costs([100.0, 120.0])))
    first = re.search(r'<tr class="regression" data-verdict="regression">(.*?)</tr>', html, re.S).group(1)
    assert FAST in first and "calibrated" in first and "each of the last 2 sessions" in first
    points = [tuple(map(float, p.split(","))) for p in re.search(r'points="([^"]+)"', first).group(1).split()]
    assert len(points) == 8 and points[-1][1] == points[-2][1] < min(y for _, y in points[:6])  # y grows downwards
    assert "1 persistent performance regression." in html


def test_a_quiet_history_flags_nothing_and_shows_what_the_runs_cost():
    """Eight sessions of ±3% machine load: no row is red; the cost table has the group's latest wall time."""
    html = str(performance_section(judge_sessions(quiet(8)), Rule(), 8, costs([100.0, 90.0, 95.0])))
    assert "No persistent performance regression." in html and 'class="regression"' not in html
    assert re.search(r"<td>converged</td><td class=\"num\">3</td>.*?<td class=\"num\">47.5</td>", html, re.S)


def test_benchmark_names_are_text():
    """A benchmark id is escaped by the template (Jinja2 autoescape), never markup."""
    doc = session(1)
    doc["benchmarks"][2]["fullname"] = "tests/x.py::test[<script>alert(1)</script>]"
    html = str(performance_section(judge_sessions([doc]), Rule(), 1, []))
    assert "<script>" not in html and "&lt;script&gt;" in html


def test_sparkline_spans_its_box_on_a_log_scale():
    """Values 1, 10, 100 land at the bottom, middle and top of the box (log scale, oldest left)."""
    s = sparkline([1.0, 10.0, 100.0])
    ys = [float(p.split(",")[1]) for p in s["points"].split()]
    assert math.isclose(ys[1], (ys[0] + ys[2]) / 2) and ys[0] > ys[2] and sparkline([])["points"] == ""
