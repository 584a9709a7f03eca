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


def test_holm_levels_are_the_levels_the_step_down_applied():
    """Rejected jobs get alpha / (m - k + 1) by rank k; the others the level at which the step-down stopped."""
    from suites.store import holm_levels

    p = np.array([1e-9, 0.5, 1e-3, 0.2, 4e-3])  # m = 5: 1e-9 at 0.002 and 1e-3 at 0.0025 rejected, 4e-3 > 0.01/3
    np.testing.assert_allclose(holm_levels(p, 0.01), [0.01 / 5, 0.01 / 3, 0.01 / 4, 0.01 / 3, 0.01 / 3])


def test_the_run_level_mdb_is_detected_by_the_run_level_verdict_with_80_percent_power():
    """A synthetic biased job (16 x 16 px, 256 spp, exponential samples) among 999 uniform null p-values,
    Holm over the 1000: at its `bias_mdb_run` the run flags it in 80% of 100 trials (binomial 99.9%
    interval 0.64-0.91: this assertion fails 0.1% of the time); at its job-level `bias_mdb` (the
    mutation: the MDB the table showed beside "no bias detected") in 10% (at most 35%).
    docs/measured/mdb-power.py measures both on 400 trials."""
    import importlib.util

    from scipy import stats

    from metrics.job import bias_metrics
    from tests.plugins import ROOT

    spec = importlib.util.spec_from_file_location("mdb_power", ROOT / "docs" / "measured" / "mdb-power.py")
    power = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(power)
    rng, truth, mask = np.random.default_rng(80), np.full((16, 16, 3), 1.3), np.ones((16, 16), bool)
    nulls = pd.DataFrame([power.in_run(bias_metrics(power.image(rng, 256), truth, mask), rng, 1000) for _ in range(15)])
    rates = {}
    for name in ("bias_mdb_run", "bias_mdb"):
        delta = float(nulls[name].median())
        rates[name] = np.mean([power.in_run(bias_metrics(power.image(rng, 256, 1 + delta), truth, mask), rng, 1000)
                               ["bias_detected"] == 1 for _ in range(100)])
    lo, hi = stats.binom.interval(0.999, 100, 0.8)
    assert lo / 100 <= rates["bias_mdb_run"] <= hi / 100 and rates["bias_mdb"] <= 0.35, rates
