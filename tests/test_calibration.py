"""The bias verdicts on real renders (issue 11): calibrated under the null, powerful on known biases.

A small calibration suite (embree, 16 x 16 px, `bssrdf-bench run`): 60 jobs
unbiased by construction (axis MIS) over 10 seeds at 16 spp (batch means) and
256 spp (pooled covariance), and
axis `normal` at the cube's edges at 1024 spp (a bias of tens of standard
errors). The unbiased jobs' p-values (those the skewness guard lets through: 40 of 60, all 30 at 256 spp)
pass a KS test of uniformity at 1e-3 and
none is flagged by the run-level verdict (Holm over the run: family-wise
false-positive rate 1%); the biased jobs are all flagged (their p-values are
below 1e-30, measured). The full measurement (1390 jobs): docs/statistics.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import stats

from reports.html.calibration import unbiased_by_construction
from suites.store import Store
from tests.cli import bench

SUITE = """
name = "calibration-ci"
description = "a small calibration suite"
seeds = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
resolution = [16, 16]

[[groups]]
name = "unbiased"
scenes = ["sphere", "corner", "slab-thin"]
implementations = ["embree"]
profiles = ["skin"]
strategies = ["mis-pbrt/single/uniform-one"]
spp = [16, 256]

[[groups]]
name = "known-bias"
scenes = ["{edges}"]
implementations = ["embree"]
profiles = ["gaussian:v=0.01"]
strategies = ["normal/mis/all"]
spp = [1024]
seeds = [0, 1]
"""


def test_calibration_suite(tmp_path):
    edges = Path(__file__).resolve().parents[1] / "suites" / "stability" / "corner-edges.toml"
    suite = tmp_path / "calibration-ci.toml"
    suite.write_text(SUITE.format(edges=edges.as_posix()))
    done = bench("run", suite, "--store", tmp_path / "s.sqlite", "--json", timeout=900)
    assert done.returncode == 0, done.stderr
    results = Store(tmp_path / "s.sqlite").results(json.loads(done.stdout)["run_id"])
    null = results[[unbiased_by_construction(s, sc) for s, sc in zip(results["strategy"], results["scene"])]]
    biased = results.drop(null.index)
    assert len(null) == 60 and len(biased) == 2
    tested = null["bias_p_sidak"].dropna()  # skin at 16 spp: some errors too skewed to test
    assert len(tested) >= 35 and np.all(null["bias_skewness"].notna())
    assert stats.kstest(tested, "uniform").pvalue > 1e-3
    assert not np.any(null["bias_detected"] == 1.0)
    assert np.all(biased["bias_detected"] == 1.0)
