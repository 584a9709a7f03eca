"""Scaling of the smoke suite from 1 to 2 local workers (issue 5: target >= 1.7x).

The reference images are computed once beforehand (a warm cache, as on every
run but the first), by a warm-up run of the same jobs at 1 spp (the ground
truths at theirs) that also compiles every JIT kernel the rounds run (numba's,
Dr.Jit's), so the rounds time the jobs, the pool start and the store writes.
Every job gets one ray-engine thread in both runs, so that the ratio is the
runner's scaling, not the embree thread pool's. The 2-worker run is the
benchmark; the 1-worker time and the speed-up, both in wall time whatever the
benchmark's timer (`make nightly` times benchmarks in CPU seconds), go to ``extra_info``.
Timing only: skipped under ``--benchmark-disable``.
"""

import dataclasses
import itertools
import time

import pytest

from bssrdf_api.registry import GROUND_TRUTH
from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import load_suite


def at_one_spp(suite):
    """The suite's jobs at 1 spp, its ground truths at theirs: every reference and every code path of
    the suite for a fraction of its time."""
    jobs = tuple(job if job.impl in GROUND_TRUTH else dataclasses.replace(job, spp=1) for job in suite.jobs)
    return dataclasses.replace(suite, jobs=jobs)


def test_smoke_suite_scaling_1_to_2_workers(benchmark, tmp_path):
    if benchmark.disabled:
        pytest.skip("timing only: run with `make bench`")
    suite = load_suite("smoke")
    stores = (tmp_path / f"run-{i}.sqlite" for i in itertools.count())

    def run(workers, jobs=suite):
        return run_suite(jobs, Store(next(stores)), LocalPool(workers, threads=1), progress=False)

    assert run(2, at_one_spp(suite)).failed == 0  # the reference cache beside the stores, the JIT caches
    start = time.perf_counter()
    one = run(1)
    seconds_1 = time.perf_counter() - start
    start = time.perf_counter()  # wall time both: the nightly's benchmark timer counts CPU seconds
    two = benchmark.pedantic(run, args=(2,), rounds=1, iterations=1)
    seconds_2 = time.perf_counter() - start
    benchmark.extra_info.update(jobs=one.jobs, seconds_1_worker=seconds_1, seconds_2_workers=seconds_2,
                                speedup=seconds_1 / seconds_2)
    assert one.failed == two.failed == 0
