"""A test-only switch that makes the benchmarked fast path cost a known fraction more.

``BSSRDF_BENCH_SLOWDOWN=0.3`` makes every call timed by a benchmark (except the
calibration workload) cost 1.3× its own CPU time: after the call returns, the
thread spins until the process has spent 0.3× the call's CPU seconds more
(`cpu_time.cpu_seconds`, the clock the nightly's benchmarks are timed with), as
30% more code would. It is how the power of the performance judgment is measured
(`perf_rates.py`); unset, it costs nothing.
"""

from __future__ import annotations

import functools
import os

from tests.benchmarks.cpu_time import cpu_seconds

SLOWDOWN_ENV = "BSSRDF_BENCH_SLOWDOWN"


def slowdown_factor() -> float:
    """The injected fraction (0 when the switch is unset)."""
    return float(os.environ.get(SLOWDOWN_ENV) or 0.0)


def slowed(fn, factor: float):
    """``fn`` made to cost ``1 + factor`` times its CPU time, by spinning after each call."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        start = cpu_seconds()
        out = fn(*args, **kwargs)
        now = cpu_seconds()
        until = now + factor * (now - start)
        while cpu_seconds() < until:
            pass
        return out

    return run
