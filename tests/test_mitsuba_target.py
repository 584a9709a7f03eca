"""Ground truth to a precision: passes until the median relative standard error reaches the target."""

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from bssrdf_api.errors import InputError
from bssrdf_api.scene import parse_scene
from impl_mitsuba.ground_truth import render_ground_truth
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.passes import FIRST_SPP, Schedule
from tests.scenes import sphere_toml

BENCH = str(Path(sys.executable).with_name("bssrdf-bench"))
MEDIUM = parse_medium("sigma_t=10,albedo=0.9")


def _sphere():
    return parse_scene(tomllib.loads(sphere_toml(8, (0.6, 0.0, 0.8), "tiny-sphere")))


def test_target_is_reached_reproducibly_and_cached(tmp_path):
    """Median relative stderr <= target; the same samples on a second render; a second call is a cache hit."""
    first = render_ground_truth(_sphere(), MEDIUM, None, 0, cache_dir=tmp_path, target_stderr=0.05)
    assert first.extra["target_reached"] and first.extra["relative_stderr"] <= 0.05
    seen = first.mask
    rel = np.sqrt(first.var[seen]) / first.mean[seen]
    assert np.median(rel.max(axis=-1)) == pytest.approx(first.extra["relative_stderr"], rel=1e-3)
    assert first.spp > FIRST_SPP  # it took more than the first pass
    fresh = render_ground_truth(_sphere(), MEDIUM, None, 0, cache_dir=None, target_stderr=0.05)
    assert fresh.spp == first.spp
    np.testing.assert_array_equal(fresh.mean, first.mean)
    assert render_ground_truth(_sphere(), MEDIUM, None, 0, cache_dir=tmp_path,
                               target_stderr=0.05).extra["cache"] == "hit"


def test_time_limit_stops_short_with_a_warning_and_no_cache_entry(tmp_path):
    result = render_ground_truth(_sphere(), MEDIUM, None, 0, cache_dir=tmp_path, target_stderr=1e-4,
                                 max_seconds=1e-3)
    assert not result.extra["target_reached"] and result.spp == FIRST_SPP
    assert any("stopped at" in w for w in result.warnings) and result.extra["cache"] == "off"
    assert not list(tmp_path.glob("*.exr"))


def test_bad_schedules_name_their_option():
    for kwargs, field in [({"spp": None}, "--spp"), ({"spp": 8, "max_seconds": 3}, "--max-seconds"),
                          ({"spp": None, "target_stderr": 2.0}, "--target-stderr"),
                          ({"spp": 4, "target_stderr": 0.1}, "--spp"),
                          ({"spp": None, "target_stderr": 0.1, "max_seconds": -1}, "--max-seconds")]:
        with pytest.raises(InputError) as err:
            Schedule.make(**kwargs)
        assert err.value.field == field


def test_command_renders_to_a_target(tmp_path):
    """The command stops at the target, says so, and hits the cache the second time; no --spp nor target: exit 2."""
    scene = tmp_path / "s.toml"
    scene.write_text(sphere_toml(8, (0.6, 0.0, 0.8), "tiny-sphere"))
    out = tmp_path / "gt.exr"
    cmd = [BENCH, "ground-truth", "--scene", str(scene), "--medium", "sigma_t=10,albedo=0.9", "--target-stderr",
           "0.1", "--out", str(out), "--cache-dir", str(tmp_path / "cache")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "cache miss" in proc.stdout
    assert float(proc.stdout.split("median relative stderr ")[1].split()[0]) <= 0.1
    assert "cache hit" in subprocess.run(cmd, capture_output=True, text=True, timeout=300).stdout
    bad = subprocess.run(cmd[:6] + ["--out", str(out)], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "--spp" in bad.stderr


def test_a_suite_compares_against_a_ground_truth_at_a_precision(tmp_path):
    """`reference_stderr` in a suite: the job's reference is rendered to that median relative stderr
    (recorded in the reference EXR), keyed apart from spp-based references; a bad value names its field."""
    from bssrdf_api.exr import read_exr
    from suites.store import Store
    from suites.suite import load_suite

    (tmp_path / "tiny.toml").write_text(sphere_toml(8, (0.6, 0.0, 0.8), "tiny-sphere"))
    suite = tmp_path / "precision.toml"
    suite.write_text('name = "precision"\nseeds = [0]\n[[groups]]\nname = "gt"\nscenes = ["tiny.toml"]\n'
                     'implementations = ["mitsuba"]\nmedia = ["sigma_t=10,albedo=0.9"]\nspp = [4]\n'
                     'compare = "ground-truth"\nreference_stderr = 0.05\n')
    (job,) = load_suite(suite).jobs
    assert job.key.endswith("compare=ground-truth@stderr=0.05") and "stderr=0.05" in job.reference.identity
    store = tmp_path / "s.sqlite"
    done = subprocess.run([BENCH, "run", str(suite), "--store", str(store), "--workers", "1"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    row = Store(store, create=False).results(done.stdout.split()[-1]).iloc[0]
    assert row["status"] == "ok" and np.isfinite(row["relmse"])
    channels, meta = read_exr(store.parent / row["exact_path"])
    mean, var = channels["R"], channels["var.R"]
    seen = channels["mask"] > 0.5
    assert meta["target_stderr"] == 0.05 and np.median(np.sqrt(var[seen]) / mean[seen]) <= 0.05 * 1.05
    suite.write_text(suite.read_text().replace("reference_stderr = 0.05", "reference_stderr = 5"))
    with pytest.raises(InputError) as err:
        load_suite(suite)
    assert err.value.field.endswith("reference_stderr")
