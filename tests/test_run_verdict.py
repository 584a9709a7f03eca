"""The run-level bias verdict (suites/store.py): Holm over a run's compared jobs, computed when read."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd

from suites.store import Store, holm, run_verdicts


def test_holm_matches_its_definition():
    """Holm's adjusted p-values: sorted p_(i) times (m - i + 1), running maximum, capped at 1."""
    p = np.array([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(holm(p), [0.03, 0.06, 0.06, 0.02])


def test_holm_holds_the_family_wise_rate():
    """2000 runs of 100 null jobs (uniform p): a run-level alarm in 1% of runs (binomial 99.9% interval
    8-35 of 2000); per-job verdicts at 1% would alarm in 63% of runs."""
    rng = np.random.default_rng(0)
    alarms = sum(bool(np.any(holm(rng.random(100)) < 0.01)) for _ in range(2000))
    assert 8 <= alarms <= 35


def test_infinite_variance_and_untested_jobs_are_left_out():
    """Jobs judged infinite-variance, or without a p-value, get NaN verdicts and do not enter the family."""
    m = pd.DataFrame({"bias_p_sidak": [1e-3, 1e-9, np.nan, 0.5], "variance_finite": [1.0, 0.0, 1.0, np.nan]})
    out = run_verdicts(m)
    np.testing.assert_allclose(out["bias_p_run"], [2e-3, np.nan, np.nan, 0.5])
    np.testing.assert_array_equal(out["bias_detected"], [1.0, np.nan, np.nan, 0.0])


def test_verdicts_follow_the_jobs_read(tmp_path):
    """A resumed run's verdicts are recomputed over all its jobs: adding a job changes the others'."""
    store = Store(tmp_path / "s.sqlite")
    store.start_run("r", "suite", "digest", {})
    job = {"status": "ok", "scene": "plane"}
    store.add_job("r", {**job, "job_key": "a"}, {"bias_p_sidak": 0.004, "variance_finite": 1.0})
    assert store.results("r")["bias_detected"].tolist() == [1.0]
    store.add_job("r", {**job, "job_key": "b"}, {"bias_p_sidak": 0.9, "variance_finite": 1.0})
    assert store.results("r")["bias_p_run"].tolist() == [0.008, 0.9]
    store.add_job("r", {**job, "job_key": "c"}, {"bias_p_sidak": 0.5, "variance_finite": 1.0})
    assert store.results("r")["bias_detected"].tolist() == [0.0, 0.0, 0.0]


def test_the_store_does_not_import_reports():
    """suites.store takes metric names as data (no cycle reports.site -> suites.store -> reports)."""
    code = "import sys, suites.store; print(any(m.startswith('reports') for m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
