"""`points`: the harness's shading points out; an outside renderer's values at them back in through `score`.

The outside renderer (OUTSIDE) runs the reference estimator
(`reference.render.estimate_point`, 1024 spp) at every point that `points`
wrote and writes R G B var.R var.G var.B with plain OpenEXR. Its image is
scored unbiased. The same values written bottom-up (row 0 at the bottom,
OpenGL's order: a pixel-order slip) keep the image mean, so the bias test
(of the image mean, metrics/bias.py) cannot see them; their relMSE is many
times the right image's: the score sees where each value belongs.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import OpenEXR
import pytest

from bssrdf_api.camera import orthographic_rays
from bssrdf_api.scene import load_scene
from reference.surface import surface_normal
from tests.cli import bench
from tests.scenes import builtin_at_resolution

OUTSIDE = '''
import sys
import numpy as np
import OpenEXR
from bssrdf_api.scene import load_scene
from reference.profile import parse_profile
from reference.render import estimate_point
from reference.strategy import Strategy

points, scene, out, order = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
data = np.load(points)
scene, profile, strategy = load_scene(scene), parse_profile("skin"), Strategy()
mean, var = np.zeros(data["P"].shape), np.zeros(data["P"].shape)
for i, j in zip(*np.nonzero(data["mask"])):
    e = estimate_point(scene, profile, strategy, data["P"][i, j], 1024, seed=int(i * 1000 + j))
    mean[i, j], var[i, j] = e.value, e.stderr ** 2
if order == "bottom-up":  # row 0 at the bottom, as OpenGL reads images
    mean, var = mean[::-1], var[::-1]
channels = {c: mean[..., k] for k, c in enumerate("RGB")} | {f"var.{c}": var[..., k] for k, c in enumerate("RGB")}
header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
OpenEXR.File(header, {k: v.astype(np.float32) for k, v in channels.items()}).write(out)
'''


@pytest.fixture(scope="module")
def corner(tmp_path_factory):
    """The corner scene at 16 x 16 pixels and its points as .npz and .exr."""
    d = tmp_path_factory.mktemp("points")
    scene = builtin_at_resolution(d, "corner", 16)
    for suffix in ("npz", "exr"):
        done = bench("points", "--scene", scene, "--out", d / f"points.{suffix}")
        assert done.returncode == 0, done.stderr
    return d, scene


def test_points_lie_on_the_pixel_rays_and_the_surface(corner):
    d, scene_path = corner
    data, scene = np.load(d / "points.npz"), load_scene(scene_path)
    P, N, mask = data["P"], data["N"], data["mask"]
    assert P.shape == (16, 16, 3) and mask.dtype == bool and 0 < mask.sum() < mask.size
    origins, view = orthographic_rays(scene.camera)
    off_ray = np.linalg.norm(np.cross(P[mask] - origins[mask], view), axis=1)
    assert off_ray.max() < 1e-12  # P is on its pixel's centre ray
    assert np.allclose([surface_normal(scene.object, p) for p in P[mask]], N[mask], atol=1e-12)
    assert not P[~mask].any() and not N[~mask].any()


def test_exr_holds_the_same_points_in_float32(corner):
    d, _ = corner
    data = np.load(d / "points.npz")
    with OpenEXR.File(str(d / "points.exr"), separate_channels=True) as f:
        ch = {name: np.array(c.pixels) for name, c in f.channels().items()}
    P = np.stack([ch[f"P.{a}"] for a in "XYZ"], axis=-1)
    assert np.array_equal(P, data["P"].astype(np.float32))
    assert np.array_equal(ch["mask"] > 0.5, data["mask"])


def test_an_outside_renderer_at_the_points_is_scored(corner):
    d, scene = corner
    (d / "outside.py").write_text(OUTSIDE)
    verdicts = {}
    for order in ("top-down", "bottom-up"):
        image = d / f"outside-{order}.exr"
        subprocess.run([sys.executable, d / "outside.py", d / "points.npz", scene, image, order], check=True)
        done = bench("score", image, "--scene", scene, "--profile", "skin", "--spp", 1024, "--json")
        assert done.returncode == 0, done.stderr
        verdicts[order] = json.loads(done.stdout)["metrics"]
    assert verdicts["top-down"]["bias_detected"] == 0
    assert verdicts["bottom-up"]["relmse"] > 10 * verdicts["top-down"]["relmse"]


def test_points_refuses_other_suffixes(tmp_path):
    done = bench("points", "--scene", "plane", "--out", tmp_path / "p.txt")
    assert done.returncode == 2 and "--out: must name a .npz or .exr file" in done.stderr
    assert not (tmp_path / "p.txt").exists()
