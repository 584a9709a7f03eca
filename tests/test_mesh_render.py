"""The fast path on the built-in meshes: every strategy, peer and a strategy plug-in render them;
shading points lie on the mesh's faces in float64; the `points` command writes them."""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api import registry
from bssrdf_api.scene import load_scene
from impl_numpy.bench import all_strategies
from impl_numpy.mesh_primary import mesh_view
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy
from tests.cli import bench
from tests.plugins import EXAMPLE, EXAMPLE_STRATEGIES, register

MESHES = ("fin", "crease", "pleat", "bumpy")


@pytest.mark.parametrize("name", MESHES)
def test_every_strategy_renders_every_mesh(name):
    scene, profile = load_scene(name).with_resolution((8, 8)), parse_profile("skin")
    for strategy in all_strategies() + [Strategy.parse(p) for p in ("pbrt-v3", "cycles-2.8", "appleseed")]:
        # the uniform disk spreads its probes over skin's widest lobe (Rm 9.6 mm, the meshes ~2 mm): at 4 spp
        # its 256 probes expect ~3 hits and may find none, at 32 spp ~28
        result = render(scene, profile, strategy, 32 if strategy.baseline else 4, 0)
        seen = result.mask
        assert seen.sum() > 10 and np.all(np.isfinite(result.mean)) and np.all(result.mean[seen] >= 0), strategy.name
        assert result.mean[seen].sum() > 0 and not result.warnings, strategy.name


def test_a_strategy_plug_in_renders_a_mesh(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    monkeypatch.syspath_prepend(str(register(tmp_path / "site", "plugin-sampler", EXAMPLE_STRATEGIES)))
    registry._entry_points.cache_clear()
    try:
        scene = load_scene("crease").with_resolution((8, 8))
        result = registry.implementation("example-disk").render(scene, parse_profile("gaussian:v=0.01"), Strategy(),
                                                                 4, 0)
    finally:
        registry._entry_points.cache_clear()
    assert result.mask.sum() > 10 and np.all(np.isfinite(result.mean)) and result.mean[result.mask].sum() > 0


@pytest.mark.parametrize("name", MESHES)
def test_shading_points_lie_on_the_faces_in_float64(name):
    scene = load_scene(name).with_resolution((24, 24))
    obj = scene.object
    P, N, mask = mesh_view(scene)
    # each point's nearest face plane along its normal: the face it lies on has that normal
    p, n = P[mask], N[mask]
    face = np.array([np.argmin(np.abs(obj.normals - m).sum(axis=1) + 1e3 * np.abs(
        np.einsum("ij,ij->i", obj.vertices[obj.faces[:, 0]] - x, obj.normals))) for x, m in zip(p[:40], n[:40])])
    gap = np.einsum("ij,ij->i", p[:40] - obj.vertices[obj.faces[face, 0]], obj.normals[face])
    assert np.abs(gap).max() < 1e-12 * obj.size and np.allclose(obj.normals[face], n[:40])
    assert np.all(n @ (scene.camera.target - scene.camera.origin) < 0)  # the camera sees the faces' fronts


def test_the_points_command_writes_a_meshs_shading_points(tmp_path):
    done = bench("points", "--scene", "fin", "--out", tmp_path / "p.npz")
    assert done.returncode == 0, done.stderr
    data = np.load(tmp_path / "p.npz")
    P, N, mask = mesh_view(load_scene("fin"))
    assert np.array_equal(data["mask"], mask) and np.array_equal(data["P"], P) and np.array_equal(data["N"], N)
