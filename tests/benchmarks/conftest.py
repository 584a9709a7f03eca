"""The benchmarks' `benchmark` fixture, with the test-only slowdown switch (`slowdown.py`) applied."""

from __future__ import annotations

import pytest
from pytest_benchmark.fixture import BenchmarkFixture

from tests.benchmarks.slowdown import slowdown_factor, slowed

CALIBRATION = "test_calibration_workload.py"


class SlowedBenchmark(BenchmarkFixture):
    """pytest-benchmark's fixture whose timed callables are made slower by ``self.slowdown``."""

    slowdown = 0.0

    def __call__(self, fn, *args, **kwargs):
        return super().__call__(slowed(fn, self.slowdown), *args, **kwargs)

    def pedantic(self, target, *args, **kwargs):
        return super().pedantic(slowed(target, self.slowdown), *args, **kwargs)


@pytest.fixture
def benchmark(benchmark, request):
    """The plugin's fixture; with ``BSSRDF_BENCH_SLOWDOWN`` set, every benchmark but the calibration
    workload is slowed by that fraction."""
    factor = slowdown_factor()
    if factor > 0 and CALIBRATION not in request.node.nodeid:
        benchmark.__class__ = SlowedBenchmark
        benchmark.slowdown = factor
    return benchmark
