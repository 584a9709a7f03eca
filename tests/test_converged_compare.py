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

import numpy as np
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


def test_a_converged_reference_carries_its_variance_to_the_jobs():
    """The cached converged image holds var.R/G/B (its variance of the mean), which the worker hands
    to the bias test as the reference's variance."""
    from bssrdf_api.exr import split_channels
    from suites.worker import compute_reference
    ref = parse_suite(_suite("converged", converged_factor=2)).jobs[0].reference
    outcome = compute_reference(ref, {})
    assert outcome["status"] == "ok", outcome["error"]
    mean, var, mask = split_channels(outcome["channels"])
    assert var is not None and np.all(var[mask] > 0) and np.all(np.isfinite(var[mask]))
    assert outcome["metadata"]["spp"] == 128 and outcome["metadata"]["strategy"] == "mis-uniform/mis/all"


def test_the_references_variance_keeps_a_noisy_reference_from_flagging_unbiased_jobs():
    """30 seeds of an unbiased job (corner, 12 x 12, 64 spp) against independent unbiased references
    four times noisier (16 spp): with the reference's variance in the test (what `converged` does) at
    most 2 are flagged (per job at 1%: P(>= 3 of 30) = 0.3%); without it (the mutation: the test
    believes the reference exact) the error's variance is 5x the assumed one and at least 3 are
    (about 25% each: P(<= 2 of 30) = 1%). With these seeds: 0 and 5."""
    from impl_numpy.render import render
    from metrics.job import job_metrics_and_maps
    from reference.profile import parse_profile
    from reference.strategy import Strategy
    from bssrdf_api.scene import load_scene
    scene, profile = load_scene("corner").with_resolution((12, 12)), parse_profile("gaussian:v=0.01")
    strategy = Strategy.parse("mis-uniform/mis/all")
    flags = {"carried": 0, "dropped": 0}
    for seed in range(30):
        job = render(scene, profile, strategy, 64, 1000 + seed)
        ref = render(scene, profile, strategy, 16, 2000 + seed)
        for mode, ref_var in (("carried", ref.var), ("dropped", None)):
            metrics, _ = job_metrics_and_maps(job, ref.mean, job.mask & ref.mask, ref_var)
            flags[mode] += metrics["bias_p_sidak"] < 0.01
    assert flags["carried"] <= 2 and flags["dropped"] >= 3, flags
