"""The performance judgment's measured rates (issue 18): false alarms on sessions with no change,
power against a 30% costlier fast path. Real benchmark sessions (`perf_rates.py`), 26 of them: 2–3 min
on a quiet machine, 10 min at load 12. It runs where benchmarks are timed (`make bench`), not in
`make test` (skipped under `--benchmark-disable`) nor in `make nightly` (deselected)."""

from __future__ import annotations

import pytest

from tests.benchmarks.perf_rates import measure


def test_false_alarm_rate_and_power(benchmark, tmp_path):
    """15 sessions with no change (every third with a process spinning beside it) give 11 nights
    judged by the persistence rule: at least 9 in 10 must pass. 11 sessions with the fast path made
    1.3× costlier (switch `BSSRDF_BENCH_SLOWDOWN`), judged after the nulls: at least 9 in 10 of the
    10 pairs of consecutive ones must fail the night. Measured (docs/report.md), three confirmation
    runs: 0 of 11 null nights failed in each, 9, 10 and 10 of 10 slowed pairs; with the calibration's
    split as the floor of a calibrated series' σ (2026-12-21), 0 of 11 and 10 of 10. Single sessions marked
    `slower` (shown, never failed) are counted in ``extra_info`` only."""
    if benchmark.disabled:
        pytest.skip("runs 26 benchmark sessions: only where benchmarks are timed (make bench)")
    out = benchmark.pedantic(measure, args=(tmp_path,), rounds=1, iterations=1)
    benchmark.extra_info.update({k: v for k, v in out.items() if isinstance(v, (int, float))})
    assert out["null_failed_nights"] <= out["null_nights"] // 10, out["null_flags"]
    assert out["slowed_failed_nights"] >= 0.9 * out["slowed_nights"], out
