"""What a run cost (`reports.run_timing`): wall time per suite group from the jobs' own outcomes."""

from __future__ import annotations

import math

import pandas as pd

from reports.run_timing import ALL, group_times, run_times, suite_groups
from suites.suite import load_suite


def test_every_nightly_job_has_its_group():
    """The nightly suite's jobs map to its eleven `[[groups]]`, each job to the first group that
    lists it (as the suite runs it once). Catches: a mapping that loses jobs or counts one twice."""
    groups = suite_groups("nightly")
    assert set(groups) == {job.key for job in load_suite("nightly").jobs}
    assert set(groups.values()) == {"converged", "peers", "reference-check", "convergence", "ground-truth",
                                    "claims-truncation", "claims-tight-kernels", "claims-tight-kernels-reference",
                                    "calibration", "cycles", "meshes"}
    assert suite_groups("a-suite-file.toml") == {}


def test_group_wall_time_spans_first_start_to_last_end():
    """Two jobs side by side (0–10 s and 5–15 s) take 15 s of wall time and 20 s of job time; a job
    of no known group counts in the whole run's leftovers."""
    results = pd.DataFrame({"job_key": ["a", "b", "c"], "seconds": [10.0, 10.0, 2.0],
                            "finished_at": ["2026-12-15T03:00:10+00:00", "2026-12-15T03:00:15+00:00",
                                            "2026-12-15T03:01:00+00:00"]})
    out = run_times({"started_at": "2026-12-15T02:59:59+00:00", "ended_at": "2026-12-15T03:01:01+00:00"},
                    results, {"a": "converged", "b": "converged"})
    assert out["wall_s"] == 62.0
    assert out["groups"]["converged"] == {"jobs": 2, "wall_s": 15.0, "job_s": 20.0}
    assert out["groups"][ALL] == {"jobs": 1, "wall_s": 2.0, "job_s": 2.0}
    assert math.isnan(group_times(results.assign(finished_at=None), {})[ALL]["wall_s"])
