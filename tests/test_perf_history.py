"""The performance judgment (`reports.perf_history`): the step rule on session series, and real sessions.

Deterministic: series in pytest-benchmark's autosave format with set medians,
each test one property of the rule. Its rates on real sessions (false alarms,
power against an injected 30% slowdown) are measured by
`tests/benchmarks/test_perf_rates.py` (`make bench`; docs/report.md).
"""

from __future__ import annotations

import math

import pytest
from scipy import stats

from reports.perf_history import Rule, failing, judge, judge_sessions
from reports.perf_series import session_series
from tests.benchmarks.perf_rates import SPEED

CAL = ["tests/benchmarks/test_calibration_workload.py::test_calibration_numpy",
       "tests/benchmarks/test_calibration_workload.py::test_calibration_embree"]
FAST = SPEED + "test_samples_per_second[uniform-disk]"
NOISE = [1.0, 1.02, 0.98, 1.01, 0.99, 1.03, 0.97, 1.0]  # ±3% between quiet sessions


def session(day: int, load: float = 1.0, fast: float = 1.0) -> dict:
    """One session in autosave form: every median ``load`` times its quiet value, the fast path
    ``fast`` times slower on top (a code change)."""
    medians = {CAL[0]: 0.01 * load, CAL[1]: 0.02 * load, FAST: 0.015 * load * fast}
    return {"datetime": f"2026-12-{day:02d}T03:00:00", "commit_info": {"id": f"c{day}"},
            "benchmarks": [{"fullname": k, "stats": {"median": v}} for k, v in medians.items()]}


def quiet(n: int) -> list[dict]:
    return [session(i + 1, load=NOISE[i % len(NOISE)]) for i in range(n)]


def fails(docs, rule=Rule()) -> list[str]:
    return [f"{e.subject} ({e.rule})" for e in failing(judge_sessions(docs, rule))]


def test_a_busy_night_fails_nothing():
    """Two sessions in a row with the whole machine 1.6× slower (calibration included): the absolute
    times step up and are shown as slower, but the calibrated ratio holds, so nothing fails.
    Catches: failing on absolute times that a calibrated ratio explains (the issue's false alarms)."""
    docs = quiet(6) + [session(7, load=1.6), session(8, load=1.6)]
    entries = {(e.subject, e.rule): e for e in judge_sessions(docs)}
    assert entries[(FAST, "absolute")].verdict == "regression" and not entries[(FAST, "absolute")].fails
    assert entries[(CAL[0], "absolute")].verdict == "regression" and not entries[(CAL[0], "absolute")].fails
    assert entries[(FAST, "calibrated")].verdict == "unchanged"
    assert fails(docs) == []


def test_a_slowdown_fails_only_when_it_persists():
    """A 30% slower fast path on a quiet machine: one session is `slower` and does not fail; the
    second in a row fails the night on the calibrated ratio. Catches: failing on the first session,
    or never (a threshold above 30% on a ±3% history)."""
    first = quiet(6) + [session(7, fast=1.3)]
    assert [e.verdict for e in judge_sessions(first) if e.rule == "calibrated"] == ["slower"] and fails(first) == []
    assert fails(first + [session(8, fast=1.3)]) == [f"{FAST} (calibrated)"]
    assert fails(first + [session(8, fast=1.3)], Rule(persist=3)) == []


SPLIT = [1.0, 1.25, 0.85, 1.15, 0.9, 1.2, 0.95, 1.1, 1.0, 1.2]  # numpy kernel / Embree batch per session


def split_session(day: int, split: float, fast: float) -> dict:
    """A session whose load slowed the calibration's numpy kernel `split` times more than its Embree
    batch, and the fast path `fast` times more than their geometric mean."""
    medians = {CAL[0]: 0.01 * math.sqrt(split), CAL[1]: 0.02 / math.sqrt(split), FAST: 0.015 * fast}
    return {"datetime": f"2026-12-{day:02d}T03:00:00", "commit_info": {"id": f"c{day}"},
            "benchmarks": [{"fullname": k, "stats": {"median": v}} for k, v in medians.items()]}


@pytest.mark.parametrize("split, step, failed", [(SPLIT, 1.3, False), (SPLIT, 2.0, True),
                                                 ([1.0] * 10, 1.3, True)])
def test_a_calibrated_series_is_no_steadier_than_the_calibrations_own_two_kernels(split, step, failed):
    """Ten sessions whose load splits the calibration's two kernels by up to ±25% (σ of their log ratio
    about 15%): a calibrated step of 30% in the last two, which that much machine can make, fails
    nothing, where the same step on a machine that slows both kernels alike (split 1) fails the night;
    a 2× step fails either way. Catches: a calibrated series trusted to a ±3% history on a machine that
    does not slow all work alike (the nightly of 2026-12-21 failed on an unchanged reference render).
    The rule's rates with this floor, on 26 real sessions (`tests/benchmarks/test_perf_rates.py`):
    0 of 11 null nights failed, 10 of 10 pairs of 1.3x-slower sessions failed (docs/report.md)."""
    docs = [split_session(i + 1, split[i], NOISE[i % len(NOISE)] * (step if i >= 8 else 1.0)) for i in range(10)]
    assert fails(docs) == ([f"{FAST} (calibrated)"] if failed else [])


def test_without_history_changes_are_reported_never_failed():
    """Four sessions leave two before the last two (fewer than `min_history` = 3): a 2× slowdown in
    the last two is reported as a change against the previous session, and nothing fails."""
    docs = quiet(2) + [session(3, fast=2.0), session(4, fast=2.0)]
    entry = next(e for e in judge_sessions(docs) if e.rule == "calibrated")
    assert entry.verdict == "no history" and math.isclose(entry.change, 0.0, abs_tol=1e-12)
    assert fails(docs) == []


@pytest.mark.parametrize("sigma, step, flagged", [(0.0, 1.2, True), (0.0, 0.8, False),
                                                  (0.05, 0.9, False), (0.05, 1.1, True)])
def test_the_step_that_counts_is_min_effect_or_the_prediction_bound(sigma, step, flagged):
    """On a flat history the step must exceed the minimum effect (10%): 1.2× that counts, 0.8× not.
    On a history of 7 sessions whose log values have σ = 1.4826 MAD = 5%, it must exceed the 99%
    prediction bound t(0.99; 6) σ √(8/7) = 16.8% in log: 0.9× that does not count, 1.1× does."""
    history = [math.exp(sigma / 1.4826 * s) for s in (-1, 1, -1, 1, 0, -1, 1)]
    bound = max(math.log(1.1), stats.t.ppf(0.99, 6) * sigma * math.sqrt(8 / 7))
    out = judge(history + [math.exp(step * bound)], Rule(persist=1))
    assert out["verdict"] == ("regression" if flagged else "unchanged")
    assert math.isclose(out["threshold"], bound)


def test_a_persistent_step_fails_below_the_one_session_bound_but_not_on_one_outlier():
    """History of 7 sessions with σ = 5%: one session must step 16.8% (log) to be slower, but two
    sessions at 14% each fail the night, each beyond the bound for a mean of two, t(0.99; 6) σ
    √(1/2 + 1/7) = 12.6%. An 80% outlier followed by a 2% session does not fail."""
    history = [math.exp(0.05 / 1.4826 * s) for s in (-1, 1, -1, 1, 0, -1, 1)]
    assert judge(history + [math.exp(0.14)], Rule(persist=1))["verdict"] == "unchanged"
    out = judge(history + [math.exp(0.14), math.exp(0.14)])
    assert out["verdict"] == "regression"
    assert math.isclose(out["persist_threshold"], stats.t.ppf(0.99, 6) * 0.05 * math.sqrt(1 / 2 + 1 / 7))
    assert judge(history + [1.8, 1.02])["verdict"] == "unchanged"


def test_in_run_ratios_come_from_one_session():
    """Weight MIS / single lobe is the ratio of the two medians of one session; embreex / Mitsuba
    the inverse of the speed-up the benchmark stores in ``extra_info``."""
    doc = {"datetime": "2026-12-01", "benchmarks": [
        {"fullname": SPEED + "test_weight_mis_against_single_lobe_on_skin[mis]", "stats": {"median": 0.3}},
        {"fullname": SPEED + "test_weight_mis_against_single_lobe_on_skin[single]", "stats": {"median": 0.2}},
        {"fullname": SPEED + "test_mitsuba_llvm_throughput", "stats": {"median": 5.0},
         "extra_info": {"ratio_interleaved": 2.0}}]}
    ratios = {name: v[0] for name, rule, v in session_series([doc]) if rule == "in-run ratio"}
    assert ratios == {"weight MIS / single lobe time (skin)": pytest.approx(1.5),
                      "embreex / Mitsuba LLVM time, same rays (interleaved)": pytest.approx(0.5)}
