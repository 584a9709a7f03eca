"""Bad input to `exact` and `estimate`: one line naming what is wrong, exit code 2, no traceback."""

from __future__ import annotations

import pytest

from tests.cli import bench, bench_json
from tests.scenes import sphere_toml

GOOD_SCENE = sphere_toml()


def assert_refused(done, *words):
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert done.stdout == ""


def scene_file(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_estimate_answers_for_a_hand_written_scene(tmp_path):
    out = bench_json("estimate", "--scene", scene_file(tmp_path, GOOD_SCENE), "--at", "0,0,1", "--spp", "64")
    assert set(out) >= {"value", "stderr", "samples", "seconds", "probe_rays"}
    assert out["samples"] == 64 and len(out["value"]) == 3


@pytest.mark.parametrize("command", ["exact", "estimate"])
@pytest.mark.parametrize("at, words", [
    ("0.5,0.1,0.9", ["--at", "not on the box"]),
    ("0.5,0.5,0.2", ["--at", "edge"]),
    ("0.5,0.5,0.5", ["--at", "edge"]),
    ("1,2", ["--at", "X,Y,Z"]),
    ("nan,0,0", ["--at"]),
])
def test_points_off_the_surface_or_on_an_edge(command, at, words):
    assert_refused(bench(command, "--scene", "corner", "--at", at), *words)


@pytest.mark.parametrize("command", ["exact", "estimate"])
@pytest.mark.parametrize("profile, words", [
    ("gaussian:v=0", ["--profile", "> 0"]),
    ("gaussian:v=-1", ["--profile", "> 0"]),
    ("gaussian:v=nan", ["--profile"]),
    ("cubic:R=inf", ["--profile"]),
    ("marble", ["--profile", "unknown profile"]),
    ("gaussian:x=1", ["--profile", "gaussian:v=VALUE"]),
])
def test_malformed_profile_specs(command, profile, words):
    assert_refused(bench(command, "--scene", "plane", "--at", "0,0,0", "--profile", profile), *words)


@pytest.mark.parametrize("body, words", [
    ('[[lobes]]\ntype = "gaussian"\nv = 0.1\nweights = [1.0, -0.5, 1.0]\n', ["weights", ">= 0"]),
    ('[[lobes]]\ntype = "gaussian"\nv = nan\nweights = [1.0, 1.0, 1.0]\n', ["lobes[0].v"]),
    ('[[lobes]]\ntype = "fog"\nv = 0.1\nweights = [1.0, 1.0, 1.0]\n', ["lobes[0].type"]),
    ('[[lobes]]\ntype = "gaussian"\nv = 0.1\nweights = [1.0, 1.0]\n', ["weights", "3 numbers"]),
    ("lobes = [", ["TOML"]),
])
def test_malformed_profile_files(tmp_path, body, words):
    path = scene_file(tmp_path, body, "profile.toml")
    assert_refused(bench("estimate", "--scene", "plane", "--at", "0,0,0", "--profile", path), *words)


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.replace("radius = 1.0", "radius = -1.0"), ["object.radius", "> 0"]),
    (lambda s: s.replace('shape = "sphere"', 'shape = "torus"'), ["object.shape"]),
    (lambda s: s.replace("[camera]", "[camera]\nfov = 30"), ["camera.fov", "unknown field"]),
    (lambda s: s.replace("resolution = [8, 8]", "resolution = [8]"), ["camera.resolution"]),
    (lambda s: s.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 1.0]"), ["camera.up", "parallel"]),
    (lambda s: s.replace("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 0.0]"), ["lights[0].direction"]),
    (lambda s: s.replace("irradiance = [1.0, 1.0, 1.0]", 'irradiance = "white"'), ["lights[0].irradiance"]),
    (lambda s: s.replace('name = "hand-written"', 'name = "x" ['), ["TOML"]),
    (lambda s: s.replace("[[lights]]", "[[nope]]"), ["lights"]),
])
def test_malformed_scene_files(tmp_path, edit, words):
    path = scene_file(tmp_path, edit(GOOD_SCENE))
    assert_refused(bench("estimate", "--scene", path, "--at", "0,0,1"), *words)


def test_inconsistent_box_and_missing_scene(tmp_path):
    box = GOOD_SCENE.replace('shape = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0',
                             'shape = "box"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, -1.0, 1.0]')
    assert_refused(bench("exact", "--scene", scene_file(tmp_path, box), "--at", "0,0,1"), "object.max")
    assert_refused(bench("exact", "--scene", tmp_path / "absent.toml", "--at", "0,0,1"), "--scene")


def test_bad_strategy_names():
    assert_refused(bench("estimate", "--scene", "plane", "--at", "0,0,0", "--axis", "diagonal"), "--axis")
    assert_refused(bench("estimate", "--scene", "plane", "--at", "0,0,0", "--spp", "1"), "--spp")
    assert_refused(bench("estimate", "--scene", "plane", "--at", "0,0,0", "--seed", "-1"), "--seed")


def test_path_options_that_name_nothing_are_refused(tmp_path):
    """Every path option that names nothing: one line naming the option, exit 2, nothing written
    (`report --benchmarks /nonexistent` once read "0 series over 0 benchmark sessions", exit 0)."""
    from suites.store import Store

    store = tmp_path / "s.sqlite"
    Store(store).start_run("r", "suite", "digest", {})
    gone = tmp_path / "gone"
    cases = [
        (("report", "r", "--store", store, "--out", tmp_path / "site", "--benchmarks", gone), "--benchmarks"),
        (("report", "r", "--store", store, "--out", tmp_path / "site", "--fit", gone / "fit.json"), "--fit"),
        (("report", "r", "--store", store, "--out", gone / "site"), "--out"),
        (("report", "r", "--store", store, "--out", tmp_path / "site", "--baseline", "nope"), "--baseline"),
        (("report", "r", "--store", gone / "s.sqlite", "--out", tmp_path / "site"), "--store"),
        (("results", "--run", "r", "--store", gone / "s.sqlite"), "--store"),
        (("render", "--scene", "plane", "--spp", "2", "--out", gone / "x.exr"), "--out"),
        (("points", "--scene", "plane", "--out", gone / "x.npz"), "--out"),
        (("render", "--scene", gone / "scene.toml", "--spp", "2", "--out", tmp_path / "x.exr"), "--scene"),
        (("render", "--scene", "plane", "--profile", gone / "p.toml", "--spp", "2", "--out", tmp_path / "x.exr"), "--profile"),
        (("run", gone / "suite.toml", "--store", tmp_path / "t.sqlite"), "SUITE"),
        (("score", gone / "x.exr", "--scene", "plane"), "IMAGE"),
    ]
    for args, field in cases:
        assert_refused(bench(*args), field)
    assert not gone.exists() and not (tmp_path / "site").exists() and not (tmp_path / "x.exr").exists()
