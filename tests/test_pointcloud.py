"""The point cloud (impl_pointcloud/, Jensen and Buhler 2002): its discretisation error, the octree's
error bound, its parameters and its place in suites (docs/point-clouds.md)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

import impl_pointcloud as pc
from bssrdf_api.errors import InputError
from bssrdf_api.scene import BUILTIN_SCENES, load_scene, parse_scene
from impl_pointcloud import points as points_module
from impl_pointcloud.exact_sum import exact_sum, kd_tree
from impl_pointcloud.hierarchy import hierarchical_sum
from impl_pointcloud.octree import build_octree
from impl_pointcloud.points import distribute
from impl_pointcloud.surface import surface_pieces
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.render import primary_hits
from reference.strategy import Strategy
from suites.suite import parse_suite
from tests.cli import bench

POINT_CLOUD = Strategy.parse("point-cloud")
V = 0.01
F_RM = 1 - np.exp(-12.46 / 2)  # the truncated Gaussian's integral over the plane (SPEC §2)


def _uniformly_lit_plane(resolution=8):
    data = json.loads(json.dumps(load_scene("plane").canonical))
    data.pop("occluders", None)
    data["camera"]["resolution"] = [resolution, resolution]
    return parse_scene(data)


def _plane_errors(ratio: float, seeds, scene=None) -> np.ndarray:
    scene = scene or _uniformly_lit_plane()
    profile = parse_profile(f"gaussian:v={V}")
    return np.array([pc.render(scene, profile, POINT_CLOUD, 1, seed, spacing=ratio * np.sqrt(V)).mean[..., 0] / F_RM - 1
                     for seed in seeds])


def predicted_rms(ratio: float) -> float:
    """Stratified points, one per square cell of side s, uniform in it: the sum's variance is
    sum_cells s^4 Var_cell(f) = s^4 (s^2 / 12) ∫|∇R|² dA, and for R a Gaussian of variance v
    ∫|∇R|² dA = 1 / (4π v²): a relative RMS error (s² / v) / sqrt(48π)."""
    return ratio**2 / np.sqrt(48 * np.pi)


def test_exact_sum_converges_at_the_stratified_rate():
    """On the uniformly lit plane the exact-sum point cloud converges to the exact value as the
    spacing s falls, at the rate of the stratified discretisation: RMS relative error
    (s²/v)/sqrt(48π), over 8 seeds × 64 pixels, within [0.8, 1.25] of it at s/√v = 0.4, 0.2, 0.1
    (over 10 disjoint sets of 8 seeds the ratio spans 0.975-1.062, 0.943-1.037 and 0.979-1.063 at the
    three spacings: seeds 0-7 are not a lucky draw), and its mean error below a fifth of it (measured:
    at most 0.041 of it; no bias beyond the truncation the exact value shares).
    Power: areas 1% too large (a wrong A_i) put the ratio at 12 at s/√v = 0.1 (`test_a_wrong_area_fails`)."""
    for ratio in (0.4, 0.2, 0.1):
        errors = _plane_errors(ratio, range(8))
        rms = float(np.sqrt(np.mean(errors**2)))
        assert 0.8 < rms / predicted_rms(ratio) < 1.25, (ratio, rms, predicted_rms(ratio))
        assert abs(errors.mean()) < predicted_rms(ratio) / 5, (ratio, errors.mean())


def test_a_wrong_area_fails(monkeypatch):
    """The mutation the convergence test must catch: every point's area 1% too large."""
    real = points_module.stratify

    def wrong(piece, spacing, rng):
        pos, normal, area = real(piece, spacing, rng)
        return pos, normal, area * 1.01

    monkeypatch.setattr(points_module, "stratify", wrong)
    rms = float(np.sqrt(np.mean(_plane_errors(0.1, range(8)) ** 2)))
    assert rms / predicted_rms(0.1) > 1.25


def _sums(scene, profile, spacing, epsilon, seed=0):
    pts = distribute(scene, surface_pieces(scene, profile.rm_max), spacing, seed)
    shading, _, mask = primary_hits(scene)
    exact = exact_sum(pts, kd_tree(pts), profile, shading[mask])
    return exact, hierarchical_sum(pts, build_octree(pts), profile, shading[mask], epsilon)[0]


@pytest.mark.parametrize("epsilon", [0.05, 0.2, 1.0])
@pytest.mark.parametrize("v", [1e-2, 1e-4])
def test_hierarchy_stays_within_its_epsilon_bound(epsilon, v):
    """The octree's extra error on the uniformly lit plane: at most ε/4 of the exact sum at every pixel.
    The bound: a node accepted under ΔΩ = A_v/d² < ε has its first-order error cancelled by the centre of
    illumination; its second-order term is A_v/(8π) |∇²R|/R = (ε/8π) u|u - 2| for u = d²/v, whose mean
    under the Gaussian is 0.19 ε; measured at most 0.17 ε (s/√v = 0.1 and 0.3, ε 0.05-1)."""
    profile = parse_profile(f"gaussian:v={v}")
    for ratio in (0.3, 0.1):
        exact, hier = _sums(_uniformly_lit_plane(), profile, ratio * np.sqrt(v), epsilon)
        assert np.max(np.abs(hier / exact - 1)) <= epsilon / 4, (ratio, np.max(np.abs(hier / exact - 1)))


def test_the_centre_of_illumination_matters(monkeypatch):
    """Mutation: nodes placed at their box's centre instead of the power-weighted centre break the ε/4 bound."""
    from impl_pointcloud import hierarchy

    real = hierarchy.hierarchical_sum

    def boxed(points, tree, profile, shading, epsilon):
        for level in tree.levels:
            level.centre[:] = (level.lo + level.hi) / 2
        return real(points, tree, profile, shading, epsilon)

    profile = parse_profile(f"gaussian:v={V}")
    scene = _uniformly_lit_plane()
    pts = distribute(scene, surface_pieces(scene, profile.rm_max), 0.3 * np.sqrt(V), 0)
    shading, _, mask = primary_hits(scene)
    exact = exact_sum(pts, kd_tree(pts), profile, shading[mask])
    hier = boxed(pts, build_octree(pts), profile, shading[mask], 0.2)[0]
    assert np.max(np.abs(hier / exact - 1)) > 0.2 / 4


@pytest.mark.parametrize("name", ["sphere", "corner", "slab-thin"])
def test_octree_at_epsilon_zero_is_the_exact_sum(name):
    """With ε = 0 no node stands for its points: the octree visits every point within Rm, as the KD-tree does."""
    scene = load_scene(name).with_resolution((8, 8))
    exact, hier = _sums(scene, parse_profile("skin"), 0.05, 0.0)
    np.testing.assert_allclose(hier, exact, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", BUILTIN_SCENES)
@pytest.mark.parametrize("epsilon", [0.0, 0.05])
def test_every_analytic_scene(name, epsilon):
    """Every built-in scene renders, sees what the exact image sees, within 3% of it at s/√v = 0.2 (relative
    RMS over the image; 0 where the exact image is 0), variance 0."""
    scene = load_scene(name).with_resolution((8, 8))
    profile = parse_profile(f"gaussian:v={V}")
    result = pc.render(scene, profile, POINT_CLOUD, 1, 0, spacing=0.2 * np.sqrt(V), epsilon=epsilon)
    ref, mask = exact_image(scene, profile)
    assert np.array_equal(result.mask, mask)
    scale = (ref[mask] ** 2).sum()
    if scale == 0:  # slab-thick: no light gets through, none may appear
        assert np.all(result.mean == 0)
    else:
        err = np.sqrt(((result.mean - ref)[mask] ** 2).sum() / scale)
        assert err < 0.03, err
    assert np.all(result.var == 0)
    assert result.extra["point_bytes"] == result.extra["point_count"] * 80 > 0
    assert result.extra["prepass_seconds"] > 0


def test_same_point_set_for_every_epsilon():
    """The point set is seeded by (seed, scene, spacing): ε changes only the evaluation."""
    scene, profile = _uniformly_lit_plane(), parse_profile(f"gaussian:v={V}")
    a = pc.render(scene, profile, POINT_CLOUD, 1, 3, spacing=0.03)
    b = pc.render(scene, profile, POINT_CLOUD, 1, 3, spacing=0.03)
    c = pc.render(scene, profile, POINT_CLOUD, 1, 4, spacing=0.03)
    assert np.array_equal(a.mean, b.mean) and not np.array_equal(a.mean, c.mean)


@pytest.mark.parametrize("params, field", [({"spacing": 0}, "spacing"), ({"spacing": -1}, "spacing"),
                                           ({}, "spacing"), ({"spacing": 0.1, "epsilon": -0.1}, "epsilon"),
                                           ({"spacing": 0.1, "epsilon": 1.5}, "epsilon"),
                                           ({"spacing": float("nan")}, "spacing"),
                                           ({"spacing": 0.1, "radius": 1}, "radius")])
def test_bad_parameters_are_input_errors(params, field):
    with pytest.raises(InputError) as err:
        pc.check_params(params)
    assert err.value.field == field


def test_a_point_set_beyond_memory_is_refused_before_it_is_allocated(monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("allocated")

    monkeypatch.setattr(sys.modules["impl_pointcloud.render"], "distribute", never)
    with pytest.raises(InputError, match=r"needs 139,626,366 points = 11,170,109,280 bytes, over the limit of 536,870,912 .*smallest spacing that fits is 0.00138 mm"):
        pc.render(load_scene("sphere"), parse_profile("gaussian:v=1e-6"), POINT_CLOUD, 1, 0, spacing=3e-4)


@pytest.mark.parametrize("args, message", [
    (["--param", "spacing=0"], "spacing: must be > 0"),
    (["--param", "spacing=0.02", "--param", "epsilon=3"], "epsilon: must lie in"),
    (["--param", "spacing=1e-5"], "points = "),
    (["--param", "spacing"], "--param: must be NAME=NUMBER")])
def test_cli_bad_parameters_one_line_exit_2(tmp_path, args, message):
    done = bench("render", "--scene", "sphere", "--impl", "point-cloud", "--strategy", "point-cloud", *args,
                 "--out", tmp_path / "x.exr")
    assert done.returncode == 2 and message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.exr").exists()


def test_estimate_takes_the_parameters(tmp_path):
    """`estimate --param` reaches the point cloud: the command prints `estimate_point` at that spacing
    (deterministic); an implementation without parameters exits 2."""
    at = ["--scene", "plane", "--profile", "gaussian:v=0.01", "--impl", "point-cloud", "--strategy", "point-cloud"]
    done = bench("estimate", *at, "--at", "0,0,0", "--param", "spacing=0.02", "--json")
    assert done.returncode == 0, done.stderr
    value = json.loads(done.stdout)["value"]
    exact = pc.estimate_point(load_scene("plane"), parse_profile("gaussian:v=0.01"), POINT_CLOUD, (0, 0, 0), 1, 0,
                              spacing=0.02)
    np.testing.assert_allclose(value, exact.value, rtol=1e-12)
    bad = bench("estimate", "--scene", "plane", "--at", "0,0,0", "--impl", "embree", "--param", "spacing=0.02")
    assert bad.returncode == 2 and "takes no parameters" in bad.stderr


def _suite(**group):
    """A suite of one point-cloud group; a key given as None is left out."""
    base = {"name": "pc", "scenes": ["plane"], "implementations": ["point-cloud"], "profiles": ["gaussian:v=0.01"],
            "strategies": ["point-cloud"], "spp": [1], "params": {"spacing": [0.02, 0.01], "epsilon": [0, 0.05]}}
    merged = {k: v for k, v in {**base, **group}.items() if v is not None}
    return parse_suite({"name": "t", "groups": [merged]})


def test_suite_params_are_a_grid_in_the_job_key():
    jobs = _suite().jobs
    assert len(jobs) == 4 and len({j.key for j in jobs}) == 4
    assert "strategy=point-cloud|epsilon=0.05|spacing=0.01|spp=1" in jobs[-1].key
    assert jobs[-1].params["spacing"] == 0.01 and jobs[-1].params["epsilon"] == 0.05
    assert len({j.derived_seed for j in jobs}) == 1  # the same point set for every parameter


@pytest.mark.parametrize("group, field", [
    ({"params": {"spacing": [0.01, -1]}}, "params.spacing"), ({"params": {"spacing": 0.01, "epsilon": 2}}, "params.epsilon"),
    ({"params": {"spacing": ["a"]}}, "params.spacing"), ({"implementations": ["embree"]}, "strategies[0]"),
    ({"strategies": ["mis-uniform/mis/all"]}, "strategies[0]"),
    ({"implementations": ["embree"], "strategies": ["mis-uniform/mis/all"]}, "params"),
    ({"params": None}, "params.spacing")])
def test_suite_refuses_bad_parameters_and_pairings(group, field):
    with pytest.raises(InputError) as err:
        _suite(**group)
    assert field in err.value.field
