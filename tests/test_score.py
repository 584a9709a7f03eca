"""`score`: an image from outside the harness, judged like the harness's own; and FLIP.

The outside program (OUTSIDE) reads a fast-path render with plain OpenEXR and
writes its pixels back, scaled or not, without the harness's header. Statistics
at the size the tests run with (corner, skin, 16 x 16 pixels, 1024 spp, bias
test at 1%), measured over 200 seeds of the fast path (docs/external.md): the
unscaled image is flagged in 2 of 200 (the false-positive rate, 1.0%), the image
scaled by 1.03 in 190 of 200 (power 95%). The seed the test uses is fixed.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import OpenEXR
import pytest

from metrics.flip import flip, flip_map
from reports.images import row_images
from suites.store import Store
from tests.cli import bench
from tests.scenes import builtin_at_resolution

SPP = 1024
OUTSIDE = '''
import sys
import numpy as np
import OpenEXR

src, dst, scale = sys.argv[1], sys.argv[2], float(sys.argv[3])
with OpenEXR.File(src, separate_channels=True) as f:
    channels = {name: np.array(c.pixels, dtype=np.float64) for name, c in f.channels().items()}
out = {}
for name, pixels in channels.items():
    if name in ("R", "G", "B") or name.startswith("batch."):
        out[name] = pixels * scale
    elif name.startswith("var."):
        out[name] = pixels * scale ** 2
header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
OpenEXR.File(header, {k: v.astype(np.float32) for k, v in out.items()}).write(dst)
'''


def score_json(*args) -> dict:
    done = bench("score", *args, "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def write_exr(path, channels: dict):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {k: np.asarray(v, dtype=np.float32) for k, v in channels.items()}).write(str(path))


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """The 16 x 16 corner scene, a fast-path render of it, and the outside program's rewrites."""
    d = tmp_path_factory.mktemp("score")
    scene = builtin_at_resolution(d, "corner", 16)
    done = bench("render", "--scene", scene, "--profile", "skin", "--impl", "embree", "--spp", SPP,
                 "--seed", 7, "--out", d / "fast.exr")
    assert done.returncode == 0, done.stderr
    (d / "outside.py").write_text(OUTSIDE)
    for name, scale in (("plain", 1.0), ("scaled", 1.03)):
        subprocess.run([sys.executable, d / "outside.py", d / "fast.exr", d / f"{name}.exr", str(scale)], check=True)
    return d, scene


def test_outside_rewrite_is_unbiased_and_scaled_is_biased(images):
    d, scene = images
    plain = score_json(d / "plain.exr", "--scene", scene, "--profile", "skin", "--spp", SPP)
    scaled = score_json(d / "scaled.exr", "--scene", scene, "--profile", "skin", "--spp", SPP)
    assert plain["metrics"]["bias_detected"] == 0
    assert scaled["metrics"]["bias_detected"] == 1
    assert scaled["bias_ci"][0] > 0  # brighter
    assert scaled["metrics"]["flip"] > plain["metrics"]["flip"]
    assert plain["notes"] == []


def test_without_variances_only_error_metrics(images, tmp_path):
    d, scene = images
    with OpenEXR.File(str(d / "plain.exr"), separate_channels=True) as f:
        rgb = {c: np.array(f.channels()[c].pixels) for c in "RGB"}
    write_exr(tmp_path / "rgb.exr", rgb)
    out = score_json(tmp_path / "rgb.exr", "--scene", scene, "--profile", "skin")
    assert out["metrics"]["bias_detected"] is None and out["bias_ci"] == [None, None]
    assert out["metrics"]["relmse"] < 0.05 and out["metrics"]["ssim"] > 0.5
    assert any("the bias test needs the variance" in note for note in out["notes"])


def test_store_records_a_run_of_its_own_that_report_shows(images, tmp_path):
    d, scene = images
    store = tmp_path / "results" / "s.sqlite"
    out = score_json(d / "plain.exr", "--scene", scene, "--profile", "skin", "--spp", SPP, "--store", store,
                     "--label", "my-renderer")
    job = Store(store, create=False).results(out["run_id"]).iloc[0]
    assert (job["impl"], job["strategy"], job["status"], job["spp"]) == ("my-renderer", "external", "ok", SPP)
    assert job["bias_detected"] == 0
    im = row_images(store.parent, job)  # the outside image's FLIP map is kept, as a job's is
    assert im.flip is not None and abs(im.flip[im.mask].mean() - job["flip"]) <= 1e-6 * job["flip"]
    done = bench("report", out["run_id"], "--store", store, "--out", tmp_path / "site")
    assert done.returncode == 0, done.stderr
    assert "my-renderer" in (tmp_path / "site" / "index.html").read_text()


def _bad(tmp_path, name, channels):
    write_exr(tmp_path / name, channels)
    return tmp_path / name


@pytest.mark.parametrize("case, problem", [
    ("wrong-size", "is 16x16 pixels; the scene's camera is 64x64"),
    ("not-exr", "is not an OpenEXR file"),
    ("no-blue", "lacks channels B"),
    ("nan-var", "NaN variances"),
    ("negative-var", "negative variances"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(images, tmp_path, case, problem):
    d, scene = images
    ones = np.ones((16, 16))
    image, on = {"wrong-size": (d / "plain.exr", "corner")}.get(case, (None, scene))
    if case == "not-exr":
        image = tmp_path / "image.exr"
        image.write_text("P3 16 16 255\n")
    elif case == "no-blue":
        image = _bad(tmp_path, "x.exr", {"R": ones, "G": ones})
    elif case in ("nan-var", "negative-var"):
        var = np.full((16, 16), np.nan if case == "nan-var" else -1.0)
        image = _bad(tmp_path, "x.exr", {"R": ones, "G": ones, "B": ones, "var.R": ones, "var.G": var, "var.B": ones})
    store = tmp_path / "store" / "s.sqlite"
    done = bench("score", image, "--scene", on, "--profile", "skin", "--store", store, "--label", "mine")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and problem in lines[0], done.stderr
    assert not store.parent.exists()


def test_flip_is_zero_for_identical_images_and_grows_with_the_error():
    rng = np.random.default_rng(1)
    ref = rng.random((16, 16, 3))
    mask = np.ones((16, 16), bool)
    errors = [flip(ref * s, ref, mask) for s in (1.0, 1.03, 1.3)]
    assert errors[0] == 0 and 0 < errors[1] < errors[2]


def test_flip_ignores_pixels_the_camera_does_not_see():
    rng = np.random.default_rng(2)
    ref, mask = rng.random((16, 16, 3)), np.zeros((16, 16), bool)
    mask[4:12, 4:12] = True
    test = ref * 1.1
    other = test.copy()
    other[~mask] = 100.0
    assert flip(test, ref, mask) == flip(other, ref, mask)
    assert flip_map(test, ref * 0, mask) is None


@pytest.mark.parametrize("nan, inf", [(np.nan, np.nan), (np.inf, 1.0)])
def test_a_nan_or_inf_image_is_broken_and_fails_with_fail_on_bias(images, tmp_path, nan, inf):
    """NaN (or Inf) in every pixel the camera sees: "broken", no metric computed from it (FLIP, relMSE
    and the bias are null); exit 0 as scored, 1 with --fail-on-bias; an unbiased image exits 0 with it
    and the 3% brighter one 1."""
    d, scene = images
    image = _bad(tmp_path, "nan.exr", {"R": np.full((16, 16), nan), "G": np.full((16, 16), inf), "B": np.ones((16, 16))})
    args = (image, "--scene", scene, "--profile", "skin")
    out = score_json(*args)
    seen = out["pixels"]
    assert out["verdict"] == (f"broken: {seen} NaN, 0 Inf pixels" if np.isnan(nan) else f"broken: 0 NaN, {seen} Inf pixels")
    assert all(out["metrics"][k] is None for k in ("flip", "relmse", "rmse", "ssim", "bias", "bias_detected"))
    done = bench("score", *args)
    assert done.returncode == 0 and "broken: " in done.stdout.splitlines()[0]
    assert bench("score", *args, "--fail-on-bias").returncode == 1
    for name, code in (("plain", 0), ("scaled", 1)):
        assert bench("score", d / f"{name}.exr", "--scene", scene, "--profile", "skin", "--spp", SPP,
                     "--fail-on-bias").returncode == code
