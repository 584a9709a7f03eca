"""`bssrdf-bench run stability` (issue 7): every hard case passes or is refused with its limit.

A pass is a job with no NaN/Inf and no bias detected against the exact value
by the run-level verdict: ``bias_detected = bias_p_run < 0.01``, with
``bias_p_run`` Holm's adjustment of the jobs' own p-values over the whole run
(suites/store.py), so the whole suite of ~70 jobs has a family-wise
false-positive rate of 1% (formerly 1% per job: ~50% for the suite). Power: a
job is flagged when its own p-value is below about 0.01 / 70 = 1.4e-4; the
jobs' ``bias_mdb`` say which relative bias that is. A refusal is an
`InputError` that names the limit it hit. A NaN, a detected bias, or a crash
fails the test, but for the blind cases: under `gaussian:v=1e4` (Rm = 353 mm around a 1 mm
object) a correct sampler expects 0.2 hits at 256 spp and may render black; a black image against
the exact value reads biased by its constant pixels (metrics/constant.py: it cannot be told from a
sampler that never reaches the light), which the test accepts for those jobs only.
"""

from __future__ import annotations

import json

from reports.html.tables import stability_status
from suites.store import Store
from tests.cli import bench

REFUSALS = {("embree", "sphere", "gaussian:v=1e-10"): "chord error"}  # below the finest sphere mesh
BLIND = "gaussian:v=10000"  # 0.2 expected hits per image: black, or a few hits


def blind(job) -> bool:
    """A black image flagged by its constant pixels alone (no effective samples)."""
    return job["profile"] == BLIND and job["bias_effective"] == 0 and job["bias_constant"] > 0


def test_stability_suite_passes_or_refuses_every_case(tmp_path):
    store = tmp_path / "stability.sqlite"
    done = bench("run", "stability", "--store", store, "--json", timeout=1200)
    summary = json.loads(done.stdout)
    results = Store(store).results(summary["run_id"])
    assert len(results) == summary["jobs"] >= 70
    for _, job in results.iterrows():
        status = stability_status(job, job["nan_count"], job["inf_count"])
        expected = REFUSALS.get((job["impl"], job["scene"], job["profile"]))
        if expected:
            assert status == "refused" and expected in job["error"], (job["job_key"], job["error"])
        else:
            assert status.startswith("pass") or (status == "FAIL" and blind(job)), \
                (job["job_key"], status, job["error"], job["bias_p_run"])
