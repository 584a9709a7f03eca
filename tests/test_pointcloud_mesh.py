"""The point cloud on mesh objects (impl_pointcloud/stratify_mesh.py, impl_pointcloud/mesh_rays.py) against
the fast path's converged value, and every point-cloud job's verdict (metrics/verdict.py).

A mesh has no exact value: the reference is the fast path (`mis-uniform/mis/all` on embree, unbiased)
at 4096 spp on the crease at 16 x 16, gaussian:v=0.01, fixed seed 0 (its own relative RMS noise
1.95%, the standard error of its image mean 0.18%). The point cloud's discretisation error is the
relative RMS error less that noise in quadrature (the two are independent).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import impl_pointcloud as pc
from bssrdf_api.scene import load_scene
from impl_pointcloud import points as points_module
from impl_pointcloud import stratify_mesh
from impl_pointcloud.mesh_rays import MeshRays
from impl_pointcloud.stratify_mesh import stratify_mesh as stratified
from impl_pointcloud.surface import surface_pieces
from metrics.verdict import job_verdict
from reference.profile import parse_profile
from reference.strategy import Strategy
from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import parse_suite

POINT_CLOUD = Strategy.parse("point-cloud")
V = 0.01


@pytest.fixture(scope="module")
def crease():
    """The crease at 16 x 16 and the fast path's converged image of it (about 10 s)."""
    from impl_numpy.render import render as fast_render

    scene, profile = load_scene("crease").with_resolution((16, 16)), parse_profile(f"gaussian:v={V}")
    return scene, profile, fast_render(scene, profile, Strategy.parse("mis-uniform/mis/all"), 4096, 0)


def _errors(crease, ratio: float, seed: int = 0):
    """The point cloud at s = ratio √v against the converged image: (discretisation error, the relative
    error of the image mean)."""
    scene, profile, ref = crease
    r = pc.render(scene, profile, POINT_CLOUD, 1, seed, spacing=ratio * np.sqrt(V))
    assert np.array_equal(r.mask, ref.mask)  # the fast path's shading points, pixel for pixel
    d, level = (r.mean - ref.mean)[ref.mask], (ref.mean[ref.mask] ** 2).sum()
    excess = (d**2).sum() / level - ref.var[ref.mask].sum() / level
    return float(np.sqrt(max(excess, 0.0))), float(d.sum() / ref.mean[ref.mask].sum())


def test_mesh_points_are_stratified_and_weighted_by_area():
    """N = round(A / s²) points, each of area A / N, on the mesh's faces with their normals; the total area is
    the mesh's (the crease: 101,760 faces), and N is the count the memory check refuses by."""
    scene = load_scene("crease")
    mesh = scene.object
    t = mesh.triangles()
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
    pos, normal, a = stratified(t, mesh.normals, 0.03, np.random.default_rng(0))
    assert len(pos) == round(area / 0.03**2) and np.allclose(a, area / len(pos)) and a.sum() == pytest.approx(area)
    assert points_module.check_memory(surface_pieces(scene, 1.0), 0.03, 1 << 30) == len(pos)
    assert np.abs(np.einsum("ij,ij->i", pos - mesh.vertices.mean(axis=0), normal)).max() < 2  # on the ball
    assert np.allclose(np.linalg.norm(normal, axis=1), 1)


def test_the_mesh_point_cloud_converges_to_the_fast_paths_value(crease):
    """The discretisation error on the crease falls with the spacing and stays below 0.3 (s/√v)²
    (0.19 at s/√v = 0.8, 0.048 at 0.4; measured over point-set seeds 0-7: 0.103-0.128 and 0.034-0.041,
    a fall ×3 per halving), and the image mean's relative error at s/√v = 0.2 is below 0.5% (seeds 0-7:
    at most 0.25%; the reference's own standard error 0.18%).
    Power: areas 1% too large (`test_wrong_mesh_point_areas_fail`) and points in an order that is not
    local (`test_an_uneven_mesh_point_set_fails`) fail it."""
    coarse, fine = _errors(crease, 0.8)[0], _errors(crease, 0.4)[0]
    assert coarse < 0.3 * 0.8**2 and fine < 0.3 * 0.4**2 and fine < coarse / 2, (coarse, fine)
    mean = _errors(crease, 0.2)[1]
    assert abs(mean) < 0.005, mean


def test_wrong_mesh_point_areas_fail(crease, monkeypatch):
    """Mutation: every point's area 1% too large puts the image mean 1% high, twice the bound."""
    real = points_module.stratify

    def wrong(piece, spacing, rng):
        pos, normal, area = real(piece, spacing, rng)
        return pos, normal, area * 1.01

    monkeypatch.setattr(points_module, "stratify", wrong)
    assert abs(_errors(crease, 0.2)[1]) > 0.005


def test_an_uneven_mesh_point_set_fails(crease, monkeypatch):
    """Mutation: pieces in a random order instead of the Morton curve's (strata scattered over the mesh, still
    unbiased on average): the error at s/√v = 0.4 is 0.11, ×2.3 the bound."""
    monkeypatch.setattr(stratify_mesh, "morton_order", lambda c: np.random.default_rng(1).permutation(len(c)))
    assert _errors(crease, 0.4)[0] > 0.3 * 0.4**2


def test_the_octree_on_a_mesh_stays_within_its_epsilon_bound(crease):
    """The hierarchy on the crease's points (s/√v = 0.2) against the exact sum of the same points: within ε/4
    at every lit pixel, as on the uniformly lit plane (measured 0.088 ε at ε = 0.05, 0.15 ε at ε = 0.2)."""
    scene, profile, _ = crease
    exact = pc.render(scene, profile, POINT_CLOUD, 1, 0, spacing=0.02)
    m = exact.mask
    lit = exact.mean[m] > 1e-3 * exact.mean[m].max()
    for epsilon in (0.05, 0.2):
        hier = pc.render(scene, profile, POINT_CLOUD, 1, 0, spacing=0.02, epsilon=epsilon)
        rel = np.abs(hier.mean[m] - exact.mean[m])[lit] / exact.mean[m][lit]
        assert 0 < rel.max() <= epsilon / 4, (epsilon, rel.max())


@pytest.mark.parametrize("name", ["crease", "bumpy"])
def test_mesh_irradiance_is_the_fast_paths(name):
    """The points' irradiance (shadow rays through `impl_pointcloud.mesh_rays`) equals the fast path's
    (`impl_numpy.irradiance`) at every point to rounding, and the mesh shadows itself: on the crease 38%
    and on the bumpy ball 9% of the points that face the light lie in a neighbouring wall's shadow."""
    from impl_numpy.context import cached_context
    from impl_numpy.irradiance import irradiance

    scene = load_scene(name)
    mesh = scene.object
    pos, normal, _ = stratified(mesh.triangles(), mesh.normals, 0.03, np.random.default_rng(0))
    e = MeshRays(scene).irradiance(pos, normal)
    ctx = cached_context(scene, parse_profile(f"gaussian:v={V}"), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(e, irradiance(ctx.shadow, scene.lights, pos, normal)[0], rtol=0, atol=1e-12)
    facing = normal @ scene.lights[0].direction > 0
    assert np.mean(e[facing, 0] == 0) > {"crease": 0.3, "bumpy": 0.05}[name]


def _run(tmp_path, groups):
    store = Store(tmp_path / "s.sqlite")
    suite = parse_suite({"name": "pcv", "resolution": [12, 12], "groups": groups})
    run = run_suite(suite, store, LocalPool(2), progress=False)
    df = store.results(run.run_id)
    assert (df["status"] == "ok").all(), df["error"].tolist()
    return df


def test_every_point_cloud_image_is_biased_by_construction_with_its_error(tmp_path):
    """Against the exact value (plane) and a converged render (crease) each point-cloud job's verdict is
    "biased by construction" with its relative RMS error (less the converged render's noise), spacing and ε:
    never "not testable", never "no bias detected"."""
    pc_group = {"implementations": ["point-cloud"], "profiles": [f"gaussian:v={V}"], "strategies": ["point-cloud"],
                "spp": [1]}
    df = _run(tmp_path, [dict(pc_group, name="plane", scenes=["plane"], params={"spacing": [0.04], "epsilon": [0, 0.2]}),
                         dict(pc_group, name="crease", scenes=["crease"], params={"spacing": [0.04]},
                              compare="converged", converged_factor=1024)])
    rows = [(r, json.loads(r["params"]), job_verdict(r)) for _, r in df.iterrows()]
    assert sorted((r["scene"], p.get("epsilon", 0)) for r, p, _ in rows) == [("crease", 0), ("plane", 0), ("plane", 0.2)]
    for r, p, v in rows:
        assert v.kind == "biased" and v.text.startswith("biased by construction: error "), v
        assert f"spacing 0.04 mm, ε {p.get('epsilon', 0):g}" in v.text
        if r["scene"] == "plane":
            assert f"{r['relative_error']:.2%} against the exact value" in v.text
        else:
            excess = np.sqrt(r["relative_error"] ** 2 - r["reference_noise"] ** 2)
            assert r["reference_noise"] > 0 and f"{excess:.2%} against the converged render (its noise of" in v.text


def test_one_point_on_a_mesh_is_the_images_pixel(crease):
    """`estimate_point` at a pixel's shading point gives that pixel of the image (the same point set); a point
    off the mesh is an `InputError`."""
    from bssrdf_api.errors import InputError

    scene, profile, ref = crease
    image = pc.render(scene, profile, POINT_CLOUD, 1, 0, spacing=0.04)
    points, _, mask = MeshRays(scene).primary_hits()
    i, j = np.argwhere(mask)[len(np.argwhere(mask)) // 2]
    one = pc.estimate_point(scene, profile, POINT_CLOUD, points[i, j], 1, 0, spacing=0.04)
    np.testing.assert_allclose(one.value, image.mean[i, j], rtol=1e-12)
    with pytest.raises(InputError, match="not on the mesh"):
        pc.estimate_point(scene, profile, POINT_CLOUD, points[i, j] * 1.01, 1, 0, spacing=0.04)


@pytest.mark.parametrize("row, text", [
    ({"relative_error": 0.0344, "reference_noise": 0.0, "exact_path": "cache/exact/a.exr"},
     "biased by construction: error 3.44% against the exact value (spacing 0.04 mm, ε 0.2)"),
    ({"relative_error": 0.05, "reference_noise": 0.03, "exact_path": "cache/converged/a.exr"},
     "biased by construction: error 4.00% against the converged render (its noise of 3.00% taken out; "
     "spacing 0.04 mm, ε 0.2)"),
    ({"relative_error": 0.02, "reference_noise": 0.03, "exact_path": "cache/converged/a.exr"},
     "biased by construction: error within the noise (3.00%) of the converged render (spacing 0.04 mm, ε 0.2)"),
    ({"exact_path": "cache/exact/a.exr"}, "biased by construction (spacing 0.04 mm, ε 0.2)")])
def test_the_point_cloud_verdict_names_its_error_spacing_and_epsilon(row, text):
    """The verdict's text from the store's columns (params as the store's JSON text); a point-cloud job
    without a reference stays "not testable: no reference"."""
    base = {"status": "ok", "impl": "point-cloud", "strategy": "point-cloud", "spp": 1,
            "params": json.dumps({"spacing": 0.04, "epsilon": 0.2})}
    v = job_verdict({**base, **row})
    assert (v.kind, v.text) == ("biased", text)
    assert job_verdict({**base, "bias": float("nan")}).text == "not testable: no reference"


@pytest.mark.parametrize("args, message", [
    (["--param", "spacing=0"], "spacing: must be > 0"),
    (["--param", "spacing=0.04", "--param", "epsilon=-1"], "epsilon: must lie in"),
    (["--param", "spacing=1e-5"], "420,637,672,677 points = ")])
def test_bad_parameters_on_a_mesh_one_line_exit_2(tmp_path, args, message):
    """Bad parameters on a mesh scene, a point set beyond memory (counted from the crease's area) among them."""
    from tests.cli import bench

    done = bench("render", "--scene", "crease", "--impl", "point-cloud", "--strategy", "point-cloud", *args,
                 "--out", tmp_path / "x.exr")
    assert done.returncode == 2 and message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.exr").exists()
