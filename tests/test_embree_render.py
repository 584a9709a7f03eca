"""The embree render: its EXR through the real CLI, thread-count independence, far-from-origin precision."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from scipy import stats

from impl_numpy.embree_scene import build_ray_scene
from impl_numpy.estimator import sample_values
from impl_numpy.primary import shading_points
from impl_numpy.probes import shading_frames
from impl_numpy.render import estimate_point, render
from bssrdf_api.exr import read_exr
from reference.profile import parse_profile
from reference.render import primary_hits
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene
from bssrdf_bench.cli import main
from metrics.sidak import sidak_level
from tests.cli import bench

CHANNELS = ["B", "G", "R", "mask", "var.B", "var.G", "var.R"]


def _small(name: str, pixels: int = 16):
    return load_scene(name).with_resolution((pixels, pixels))


def test_render_command_writes_the_exr_channels_and_header(tmp_path):
    """`render --impl embree` writes R, G, B, var.*, mask and the run's identity; mask = camera coverage."""
    out = tmp_path / "corner.exr"
    done = bench("render", "--scene", "corner", "--profile", "skin", "--impl", "embree", "--axis", "mis-pbrt",
                 "--lobe", "single", "--hits", "reservoir-4", "--spp", "4", "--seed", "3", "--out", out)
    assert done.returncode == 0, done.stderr
    channels, meta = read_exr(out)
    assert sorted(c for c in channels if not c.startswith(("batch.", "cov.", "m3."))) == CHANNELS  # + API 1.1-1.2 data
    assert {k: meta[k] for k in ("scene", "strategy", "spp", "seed", "impl")} == {
        "scene": "corner", "strategy": "mis-pbrt/single/reservoir-4", "spp": 4, "seed": 3, "impl": "embree"}
    assert meta["profile"] == parse_profile("skin").spec and meta["version"]
    _, _, mask = primary_hits(load_scene("corner"))
    assert np.array_equal(channels["mask"] == 1, mask)
    assert channels["R"][mask].mean() > 0 and np.all(channels["R"][~mask] == 0)


def test_render_command_rejects_bad_input_and_writes_nothing(tmp_path, capsys):
    """One line on stderr and exit 2 (the CLI's `main`, in process), no file left behind."""
    for args in (["--spp", "0"], ["--threads", "0"], ["--seed", "-1"], ["--impl", "cuda"], ["--lobe", "both"]):
        assert main(["render", "--scene", "plane", "--out", str(tmp_path / "x.exr"), *args]) == 2, args
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main(["render", "--scene", "plane", "--out", str(tmp_path / "x.png")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_estimate_command_gives_the_reference_json_keys(capsys):
    args = ["estimate", "--scene", "sphere", "--at", "0,0,1", "--spp", "256", "--json"]
    outputs = []
    for impl in ("embree", "reference"):
        assert main([*args, "--impl", impl]) == 0
        outputs.append(json.loads(capsys.readouterr().out))
    assert outputs[0].keys() == outputs[1].keys() and outputs[0]["samples"] == 256


def test_images_do_not_depend_on_the_thread_count():
    """Random streams are per 16 x 16 tile: 1 and 3 threads give bit-identical images."""
    scene, profile = _small("slab", 40), parse_profile("gaussian:v=0.01")
    a = render(scene, profile, Strategy("mis-uniform", "mis", "uniform-one"), 8, 1, threads=1)
    b = render(scene, profile, Strategy("mis-uniform", "mis", "uniform-one"), 8, 1, threads=3)
    assert np.array_equal(a.mean, b.mean) and np.array_equal(a.var, b.var)


def test_skipping_shadow_rays_where_nothing_can_block_a_light_changes_no_value():
    """No occluder and a convex object (sphere, cube): V = 1 without a shadow ray (impl_numpy/context.py);
    casting them against the object anyway gives the same sample values, bit for bit. With an
    occluder (plane) the rays are cast."""
    for name in ("sphere", "corner"):
        points, normals, mask, ctx = shading_points(load_scene(name), parse_profile("skin"))
        with_rays = dataclasses.replace(ctx, shadow=build_ray_scene([ctx.mesh], ctx.object.origin))
        P, frames = np.repeat(points[mask][::5], 64, axis=0), np.repeat(shading_frames(normals[mask][::5]), 64, axis=0)
        for strategy in ("mis-uniform/mis/all", "normal/single/reservoir-4", "cycles-2.8"):
            skipped, cast = (sample_values(c, Strategy.parse(strategy), P, frames, np.random.default_rng(1))
                             for c in (ctx, with_rays))
            assert ctx.shadow is None and skipped.shadow_rays == 0 < cast.shadow_rays
            assert np.array_equal(skipped.values, cast.values), (name, strategy)
    assert shading_points(load_scene("plane"), parse_profile("skin"))[3].shadow is not None


def test_a_scene_far_from_the_origin_gives_the_same_value():
    """Moved by 1e5 mm, float32 rays about the local origin keep their precision (z-test, false positives 1e-3)."""
    scene, profile, strategy = load_scene("sphere"), parse_profile("gaussian:v=0.01"), Strategy()
    offset = np.array([1e5, -2e5, 5e4])
    near = estimate_point(scene, profile, strategy, np.array([0.6, 0.0, 0.8]), 1 << 15, 2)
    far = estimate_point(scene.translated(offset), profile, strategy, np.array([0.6, 0.0, 0.8]) + offset, 1 << 15, 2)
    z = (far.value - near.value) / np.hypot(far.stderr, near.stderr)
    assert np.all(2 * stats.norm.sf(np.abs(z)) > sidak_level(1e-3, 3)), z
