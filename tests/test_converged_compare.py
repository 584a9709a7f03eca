"""compare = "converged" (suites/suite.py, suites/jobs.py, suites/worker.py): a group judged against a
cached render by a trusted unbiased strategy at a multiple of the job's spp, its variance carried
into the bias test.

The run tests are small calibrations where the truth is known. On the analytic corner, where
`exact` is the truth, an unbiased strategy is not flagged against either reference and axis
`normal`, biased at the cube's edges (SPEC §3), is flagged against both; on the pleated mesh,
`normal` is flagged and axis MIS is not. False-positive rate of each "not flagged" assertion (per
job, bias_p_sidak < 0.01, measured by `python -m tools.converged_calibration --seeds 200` on
corner, sphere and slab-thin: 0.5-1% against the converged render, 0.5-1% against the exact image,
docs/measured/meshes-converged-calibration.txt); the run-level Holm verdict used here is no looser.
Power: axis `normal` (the named defect, a missing density at faces perpendicular to N) is flagged
in 200 of 200 seeds on the corner both ways; it is the mutation that fails the "same verdicts" test
if the converged reference hid a bias. Fixed seeds keep these deterministic.
"""

from __future__ import annotations

import pytest

from bssrdf_api.errors import InputError
from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import parse_suite


def _suite(compare: str, scene: str = "corner", **extra):
    return {"name": "conv", "resolution": [12, 12], "groups": [{
        "name": "g", "scenes": [scene], "implementations": ["embree"], "profiles": ["gaussian:v=0.01"],
        "strategies": ["mis-uniform/mis/all", "normal/mis/all"], "spp": [64], "compare": compare, **extra}]}


def test_converged_jobs_name_their_trusted_reference_in_the_key():
    jobs = parse_suite(_suite("converged")).jobs
    assert jobs[0].key.endswith("|compare=converged@embree:mis-uniform/mis/all@1024")
    ref = jobs[0].reference
    assert (ref.kind, ref.spp, ref.strategy, ref.impl) == ("converged", 1024, "mis-uniform/mis/all", "embree")
    assert jobs[0].reference == jobs[1].reference  # one converged render serves the group's strategies
    assert parse_suite(_suite("converged", converged_factor=4)).jobs[0].reference.spp == 256


@pytest.mark.parametrize("extra, field", [({"converged_strategy": "normal/mis/all"}, "converged_strategy"),
                                          ({"converged_strategy": "pbrt-v3"}, "converged_strategy"),
                                          ({"converged_factor": 1}, "converged_factor"),
                                          ({"converged_impl": "nope"}, "converged_impl")])
def test_a_converged_reference_must_be_trusted(extra, field):
    with pytest.raises(InputError, match=field):
        parse_suite(_suite("converged", **extra))


def test_converged_keys_apply_only_to_a_converged_comparison():
    with pytest.raises(InputError, match="converged_factor"):
        parse_suite(_suite("exact", converged_factor=4))


def test_converged_and_exact_give_the_same_verdicts_on_the_corner(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    verdicts = {}
    for compare in ("exact", "converged"):
        run = run_suite(parse_suite(_suite(compare)), store, LocalPool(2), progress=False)
        df = store.results(run.run_id)
        assert (df["status"] == "ok").all(), df["error"].tolist()
        verdicts[compare] = dict(zip(df["strategy"], df["bias_detected"].astype(bool)))
        if compare == "converged":
            assert df["exact_path"].str.startswith("cache/converged/").all()
    assert verdicts["exact"] == verdicts["converged"] == {"mis-uniform/mis/all": False, "normal/mis/all": True}


def test_axis_normal_is_caught_at_the_pleats_folds_against_a_converged_render(tmp_path):
    """On the pleated mesh (every wall perpendicular to the next: bssrdf_api/meshes/pleat.py), with no
    exact value: axis `normal` (-27% at 2048 spp, 32 x 32) is flagged, the unbiased axis MIS is not."""
    store = Store(tmp_path / "s.sqlite")
    run = run_suite(parse_suite(_suite("converged", scene="pleat")), store, LocalPool(2), progress=False)
    df = store.results(run.run_id)
    assert (df["status"] == "ok").all(), df["error"].tolist()
    assert dict(zip(df["strategy"], df["bias_detected"].astype(bool))) == {"mis-uniform/mis/all": False,
                                                                           "normal/mis/all": True}


@pytest.mark.parametrize("extra", [{"compare": "exact"}, {"compare": "converged", "implementations": ["reference"]}])
def test_a_mesh_scene_is_refused_where_only_analytic_shapes_apply(extra):
    data = _suite("converged", scene="pleat")
    data["groups"][0].update(extra)
    with pytest.raises(InputError, match="'pleat' is a mesh: .* not applicable"):
        parse_suite(data)
