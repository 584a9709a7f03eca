"""The regression tests of `reports.regression` (calibrated; they catch an injected variance change)
and the exit codes of `--fail-on-regression` (correctness against performance)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from reports.regression import bias_change, error_change, variance_change
from suites.store import Store
from tests.cli import bench
from tests.test_perf_history import quiet, session
from tests.test_report_data import add_run, exact_image, render

INJECTED = ("embree", "mis-uniform/mis/all")


@pytest.fixture(scope="module")
def store_path(tmp_path_factory):
    """Four runs of one suite: baseline (seed 1), its rerun with the same seed, a statistically
    identical run (seed 2), and a run whose embree mis-uniform jobs have 1.5× the variance (seed 3)."""
    path = tmp_path_factory.mktemp("store") / "bssrdf.sqlite"
    store = Store(path)
    add_run(store, "base", seed=1, started_at="2026-12-01T00:00:00")
    add_run(store, "rerun", seed=1, started_at="2026-12-02T00:00:00")
    add_run(store, "same", seed=2, started_at="2026-12-03T00:00:00")
    add_run(store, "worse", seed=3, started_at="2026-12-04T00:00:00", variance_factor={INJECTED: 1.5})
    store.close()
    return path


def report(store_path, tmp_path, run, baseline):
    (tmp_path / "no-sessions").mkdir(exist_ok=True)  # an empty benchmark folder: no performance judgment
    return bench("report", run, "--baseline", baseline, "--store", store_path, "--out", tmp_path / run,
                 "--benchmarks", tmp_path / "no-sessions", "--fail-on-regression")


def test_injected_variance_regression_is_flagged(store_path, tmp_path):
    """1.5× the variance on one implementation × strategy fails `--fail-on-regression` (exit 1), every
    flagged change is on the injected jobs, and the 16 and 64 spp variance tests are among them.
    Catches: a regression test too weak to see a 50% variance increase over 24×24 pixels, or one
    that blames jobs that did not change."""
    done = report(store_path, tmp_path, "worse", "base")
    assert done.returncode == 1, done.stdout + done.stderr
    flagged = [line for line in done.stdout.splitlines() if line.startswith("  REGRESSION")]
    assert all("embree · mis-uniform/mis/all" in line for line in flagged), flagged
    assert {spp for spp in (16, 64) if any("variance: " in l and f"· {spp} spp" in l for l in flagged)} == {16, 64}


def test_statistically_identical_run_is_not_flagged(store_path, tmp_path):
    """A run with other seeds but the same estimator passes (exit 0). The family-wise false-positive
    rate is 1% (Šidák over the 72 tests), so with this fixed seed the check fails with probability
    ≤ 1% for a random choice of seeds; a test that ignores the pixels' own noise would fail here."""
    done = report(store_path, tmp_path, "same", "base")
    assert done.returncode == 0, done.stdout + done.stderr
    assert " 0 regressions" in done.stdout


def test_rerun_with_the_same_seeds_changes_nothing(store_path, tmp_path):
    """Bit-identical images give p = 1 in every test (no division by a zero variance, no NaN)."""
    done = report(store_path, tmp_path, "rerun", "previous")
    assert done.returncode == 0 and " 0 regressions" in done.stdout, done.stdout + done.stderr


@pytest.mark.parametrize("test", ["variance", "bias", "error"])
def test_each_test_holds_its_false_positive_rate(test):
    """At nominal level 5%, over 300 pairs of independent 16×16 renders of the same heavy-tailed
    estimator (Gamma(2) weights, 8 spp), each test rejects no more often than the binomial 99.9%
    quantile of 300 × 5% allows (measured: variance 4.5%, bias 4.3%, error 4.5% over 400 pairs).
    A classical F test on the mean variances rejects 11% here (17% with Gamma(0.5), 36% at 32 spp):
    that is the wrong implementation this catches."""
    exact, mask = exact_image(16)
    rng = np.random.default_rng(7)
    rejections, trials = 0, 300
    for _ in range(trials):
        a, b = render(exact, mask, 8, rng), render(exact, mask, 8, rng)
        p = {"variance": lambda: variance_change(a.var, b.var, mask)[3],
             "bias": lambda: bias_change(a.mean, a.var, b.mean, b.var, mask, exact)[3],
             "error": lambda: error_change(a.mean, b.mean, exact, mask)[3]}[test]()
        rejections += p < 0.05
    assert rejections <= stats.binom.ppf(0.999, trials, 0.05)


def bench_history(root, fast: list[float]):
    """Benchmark sessions in autosave form under ``root``: quiet ones, then the fast path ``fast`` times slower."""
    folder = root / "Linux-CPython-3.11-64bit"
    folder.mkdir(parents=True)
    docs = quiet(6) + [session(7 + i, fast=f) for i, f in enumerate(fast)]
    for i, doc in enumerate(docs):
        (folder / f"{i + 1:04d}_session.json").write_text(json.dumps(doc))
    return root


@pytest.mark.parametrize("run, code", [("same", 3), ("worse", 1)])
def test_fail_on_regression_tells_correctness_from_performance(store_path, tmp_path, run, code):
    """Two sessions of a 30% costlier fast path after six quiet ones: exit 3 when that persistent
    performance regression is all there is, 1 when a correctness regression is flagged too (it wins);
    stderr counts both kinds, stdout names the series and the rule that flagged it."""
    done = bench("report", run, "--baseline", "base", "--store", store_path, "--out", tmp_path / "site",
                 "--benchmarks", bench_history(tmp_path / "bench", [1.3, 1.3]), "--fail-on-regression")
    assert done.returncode == code, done.stdout + done.stderr
    (perf,) = [line for line in done.stdout.splitlines() if line.startswith("  PERFORMANCE REGRESSION")]
    assert "samples_per_second[uniform-disk] (calibrated)" in perf and "each of the last 2 sessions" in perf
    assert "1 persistent performance regressions" in done.stderr, done.stderr
