"""The report's "Blender Cycles" section (reports/html/cycles.py) on a real run: Cycles and our model of it
on the plane and the slab (16 x 16 px, two seeds, Cycles at 256 spp, the fast path at 2048).

The test of Cycles against the model is the harness's bias test with the model's image as a noisy
reference (Welch per channel, Šidák). Its null rate, measured on known nulls
(docs/measured/cycles-pair-null.py): the fast path's `cycles-5.0` at 256 spp against itself at 2048 on
another seed flags 0 of 100 (slab) and 1 of 100 (sphere) at 1%; real Cycles against real Cycles, 0 of 30;
the rows here are judged at 1% with Holm over the table. Power, shown
here by a mutation: pairing Cycles with `cycles-5.0-area` (step 1 corrected: 1.0 against Cycles' 1.69 on
the slab) reads "differ", at p < 1e-6.
"""

from __future__ import annotations

import pytest

from impl_cycles import install
from reports.html import cycles as section
from reports.site import report_context
from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import parse_suite

pytestmark = pytest.mark.skipif(install.unavailable() is not None, reason=str(install.unavailable()))
GREY = "cycles-burley:color=0.8,radius=1,scale=1"


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("cycles") / "s.sqlite")
    cell = {"scenes": ["plane", "slab"], "profiles": [GREY]}
    suite = parse_suite({"name": "t", "resolution": [16, 16], "seeds": [0, 1], "groups": [
        dict(cell, implementations=["cycles"], strategies=["mis-pbrt/mis/all"], spp=[256]),
        dict(cell, implementations=["embree"], strategies=list(section.SHOWN), spp=[2048])]})
    run = run_suite(suite, store, LocalPool(2), progress=False)
    return report_context(store, run.run_id, None, None, [], 0.01)


def test_each_cycles_job_has_its_ratio_verdict_and_cause(ctx):
    rows = {r["scene"]: r for r in section.cycles_rows(ctx)}
    assert sorted(rows) == ["plane", "slab"]
    assert rows["plane"]["verdicts"]["cycles"]["kind"] == "unbiased" and rows["plane"]["cause"] == "—"
    assert rows["slab"]["verdicts"]["cycles"]["text"] == "biased in 2 of 2 seeds"
    assert 1.6 < rows["slab"]["ratios"]["cycles"].value[0] < 1.8
    assert rows["slab"]["cause"] == section.CAUSES[section.STEP_1]
    assert all(r["agree"] for r in rows.values())


def test_a_model_that_is_not_cycles_differs(ctx):
    slab = next(r for r in section.cycles_rows(ctx) if r["scene"] == "slab")
    cycles_jobs = ctx.results[(ctx.results["impl"] == "cycles") & (ctx.results["scene"] == "slab")]
    cycles = section.pooled([ctx.images(j, batches=True) for _, j in cycles_jobs.iterrows()])
    model = section.pooled([ctx.images(j, batches=True) for j in slab["peers"][section.STEP_1]])
    test = section.against_model(cycles, 2 * slab["spp"], model)
    assert test["bias_p_sidak"] < 1e-6


def test_the_section_shows_the_plot_and_the_table(ctx):
    html = section.cycles_section(ctx)
    assert "<svg" in html and html.count("<tr>") == 3 and "agree" in html
