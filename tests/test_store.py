"""The SQLite results store: append-only rows, the read API, and files it must refuse untouched."""

import math
import sqlite3

import pytest

from bssrdf_bench.cli import main
from metrics.job import METRIC_NAMES
from bssrdf_api.errors import InputError
from suites.store import Store

PROVENANCE = {"git_commit": "abc", "git_dirty": 0, "versions": {"numpy": "2"}, "machine": {"cpus": 2},
              "mitsuba_variant": None, "mitsuba_variant_reason": "none"}


def _job(key, status="ok"):
    return {"job_key": key, "scene": "plane", "profile": "skin", "impl": "reference", "strategy": "uniform-disk",
            "spp": 4, "seed": 0, "params": {"resolution": None}, "status": status, "error": None,
            "seconds": 1.5, "warnings": []}


def test_round_trip_and_append_only(tmp_path):
    """A job is written once; writing its key again adds nothing. NaN metrics read back as NaN."""
    store = Store(tmp_path / "s.sqlite")
    store.start_run("r1", "smoke", "d", PROVENANCE)
    metrics = dict.fromkeys(METRIC_NAMES, 0.5) | {"ssim": math.nan}
    assert store.add_job("r1", _job("b"), metrics)
    assert store.add_job("r1", _job("a", status="failed"), {})
    assert not store.add_job("r1", _job("b"), dict.fromkeys(METRIC_NAMES, 9.0))
    df = store.results("r1")
    assert df["job_key"].tolist() == ["a", "b"]
    assert set(METRIC_NAMES) <= set(df.columns)
    assert df.loc[1, "relmse"] == 0.5 and math.isnan(df.loc[1, "ssim"]) and math.isnan(df.loc[0, "relmse"])
    assert df.loc[0, "seconds"] == 1.5  # a failed job keeps its time
    run = store.run("r1")
    assert (run["jobs"], run["failed"], run["versions"], run["git_dirty"]) == (2, 1, {"numpy": "2"}, False)


def test_runs_newest_first_and_filtered(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    for run_id, suite in (("r1", "smoke"), ("r2", "nightly"), ("r3", "smoke")):
        store.start_run(run_id, suite, "d", PROVENANCE)
    assert [r["run_id"] for r in store.runs()][0] == "r3"
    assert [r["run_id"] for r in store.runs("smoke")] == ["r3", "r1"]
    with pytest.raises(InputError):
        store.run("r9")


@pytest.mark.parametrize("content", [b"hello, not a database\n" * 10,
                                     b"SQLite format 3\x00" + b"\xff" * 4000])
def test_non_sqlite_or_corrupt_file_is_refused_untouched(tmp_path, content, capsys):
    """A text file or a corrupt SQLite file: exit 2 with a message, and the file's bytes unchanged."""
    path = tmp_path / "s.sqlite"
    path.write_bytes(content)
    with pytest.raises(InputError):
        Store(path)
    assert main(["runs", "--store", str(path)]) == 2
    assert "--store" in capsys.readouterr().err
    assert path.read_bytes() == content


def test_foreign_sqlite_database_is_refused(tmp_path):
    """An SQLite file of another application is not written to."""
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE accounts (id INTEGER)")
    before = path.read_bytes()
    with pytest.raises(InputError, match="something else"):
        Store(path)
    assert path.read_bytes() == before


def test_reading_a_missing_store_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no store"):
        Store(tmp_path / "missing.sqlite", create=False)
    assert not (tmp_path / "missing.sqlite").exists()
