"""Outputs never destroy what is already there: the store, its images, a folder, a reader's file."""

from __future__ import annotations

import json
from pathlib import Path

from tests.cli import bench

SUITE = """
name = "tiny"
resolution = [8, 8]
[[groups]]
scenes = ["plane"]
implementations = ["reference"]
profiles = ["gaussian:v=0.01"]
strategies = ["normal/mis/all"]
spp = [8]
"""


def refused(done, *words):
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert all(w in done.stderr for w in words), done.stderr


def tiny_run(tmp_path) -> Path:
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE)
    store = tmp_path / "store" / "bssrdf.sqlite"
    assert bench("run", suite, "--store", store, "--workers", "1").returncode == 0
    return store


def test_report_refuses_the_store_folder_and_foreign_folders(tmp_path):
    store = tiny_run(tmp_path)
    before = sorted(p.name for p in store.parent.iterdir())
    refused(bench("report", "latest", "--store", store, "--out", store.parent), "--out", "store")
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    refused(bench("report", "latest", "--store", store, "--out", other), "--out")
    assert sorted(p.name for p in store.parent.iterdir()) == before and (other / "keep.txt").exists()
    out = tmp_path / "report"
    for _ in range(2):  # a report folder we wrote is replaced
        assert bench("report", "latest", "--store", store, "--out", out).returncode == 0
    assert (out / "index.html").is_file()


def test_reading_commands_and_a_bad_resume_write_nothing(tmp_path):
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    refused(bench("runs", "--store", empty), "--store")
    assert empty.read_bytes() == b""
    fresh = tmp_path / "new" / "fresh.sqlite"
    refused(bench("run", "smoke", "--store", fresh, "--resume", "nope"), "--store")
    assert not fresh.exists()
    store = tiny_run(tmp_path)
    refused(bench("run", tmp_path / "tiny.toml", "--store", store, "--resume", "nope"), "--resume", "nope")


def test_a_damaged_cached_reference_is_rendered_again(tmp_path):
    store = tiny_run(tmp_path)
    for cached in (store.parent / "cache").rglob("*.exr"):
        cached.write_bytes(b"truncated")
    done = bench("run", tmp_path / "tiny.toml", "--store", store, "--workers", "1", "--json")
    assert done.returncode == 0, done.stderr


def test_run_no_report_writes_the_results_and_no_report(tmp_path):
    """`make nightly` writes its report itself: `run --no-report` stores every job and writes none."""
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE)
    store = tmp_path / "store" / "bssrdf.sqlite"
    done = bench("run", suite, "--store", store, "--workers", "1", "--no-report", "--json")
    result = json.loads(done.stdout)
    assert done.returncode == 0 and result["report"] is None and result["jobs"] == 1
    assert not (store.parent / "reports").exists() and (store.parent / "images").is_dir()
