"""The results store: one SQLite file, append-only, one transaction per job.

Schema (docs/ARCHITECTURE.md): ``runs``, ``jobs`` and ``metrics``. The store
is opened in WAL mode with a busy timeout, so that two runs can write to it
at once; every write is a short ``BEGIN IMMEDIATE`` transaction. Job rows are
never updated or deleted: a job key is written once per run (resuming a run
adds only the missing keys). Images live as EXR files beside the store,
referenced by a path relative to the store's directory and their SHA-256.

A file that is not SQLite, is corrupt, or is an SQLite database of something
else is refused with `InputError` and left untouched.

Metric names are data: any name a worker writes becomes a column. One column
is derived when results are read, so that a resumed run stays right: the
run-level ``bias_p_run``, Holm's adjustment of the jobs' ``bias_p_sidak`` over
the run's compared jobs whose variance is not judged infinite,
``bias_detected = bias_p_run < RUN_ALPHA``, and ``bias_mdb_run``, the relative bias that verdict
detects with 80% power at the Holm level it applied to the job (`holm_levels`; docs/statistics.md).
"""

from __future__ import annotations

import json
import math
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from bssrdf_api.errors import InputError
from metrics.bias import BIAS_ALPHA, rescale_mdb

APPLICATION_ID = 0x42535344  # "BSSD": marks an SQLite file as a bssrdf-bench store
BUSY_TIMEOUT_MS = 60_000
SQLITE_MAGIC = b"SQLite format 3\x00"
RUN_ALPHA = 0.01  # family-wise false-positive rate of a run's bias verdicts

SCHEMA = {
    "runs": """CREATE TABLE IF NOT EXISTS runs (
        run_id TEXT PRIMARY KEY, suite TEXT NOT NULL, suite_digest TEXT NOT NULL,
        started_at TEXT NOT NULL, ended_at TEXT, status TEXT NOT NULL,
        git_commit TEXT, git_dirty INTEGER, versions TEXT, machine TEXT,
        mitsuba_variant TEXT, mitsuba_variant_reason TEXT)""",
    "jobs": """CREATE TABLE IF NOT EXISTS jobs (
        run_id TEXT NOT NULL REFERENCES runs(run_id), job_key TEXT NOT NULL,
        scene TEXT, profile TEXT, medium TEXT, impl TEXT, strategy TEXT, spp INTEGER, seed INTEGER,
        params TEXT, status TEXT NOT NULL CHECK (status IN ('ok', 'failed')), error TEXT,
        seconds REAL, probe_rays INTEGER, image_path TEXT, image_sha256 TEXT,
        exact_path TEXT, exact_sha256 TEXT, warnings TEXT, finished_at TEXT,
        PRIMARY KEY (run_id, job_key))""",
    "metrics": """CREATE TABLE IF NOT EXISTS metrics (
        run_id TEXT NOT NULL, job_key TEXT NOT NULL, name TEXT NOT NULL, value REAL,
        PRIMARY KEY (run_id, job_key, name))""",
}
JOB_COLUMNS = ("run_id", "job_key", "scene", "profile", "medium", "impl", "strategy", "spp", "seed", "params",
               "status", "error", "seconds", "probe_rays", "image_path", "image_sha256", "exact_path",
               "exact_sha256", "warnings", "finished_at")
RUN_COLUMNS = ("run_id", "suite", "suite_digest", "started_at", "ended_at", "status", "git_commit", "git_dirty",
               "versions", "machine", "mitsuba_variant", "mitsuba_variant_reason")


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class Store:
    """An open results store. ``Store(path)`` creates the file if it does not exist;
    ``create=False`` opens an existing store to read, without writing to the file
    (a missing file or one that is not a store is an `InputError`)."""

    def __init__(self, path: str | Path, create: bool = True):
        self.path = Path(path)
        if not create and not self.path.exists():
            raise InputError("--store", f"no store at {self.path}")
        _check_file(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_MS / 1000, isolation_level=None)
            self._db.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
            self._init_schema() if create else self._check_existing()
        except sqlite3.DatabaseError as exc:
            raise InputError("--store", f"{self.path} is not a usable SQLite store ({exc})") from None

    @property
    def root(self) -> Path:
        """The directory that image paths are relative to."""
        return self.path.parent

    def close(self):
        self._db.close()

    def _check_existing(self):
        """A store opened only to read is checked, never written: no tables, no pragmas."""
        app_id = self._db.execute("PRAGMA application_id").fetchone()[0]
        tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if app_id != APPLICATION_ID or not set(SCHEMA) <= tables:
            raise InputError("--store", f"{self.path} is not a bssrdf-bench results store")

    def _init_schema(self):
        db = self._db
        db.execute("BEGIN IMMEDIATE")
        try:
            app_id = db.execute("PRAGMA application_id").fetchone()[0]
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            _check_ours(self.path, app_id, tables)
            for ddl in SCHEMA.values():
                db.execute(ddl)
            db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            for table, columns in (("runs", RUN_COLUMNS), ("jobs", JOB_COLUMNS)):
                have = {r[1] for r in db.execute(f"PRAGMA table_info({table})")}
                if not set(columns) <= have:
                    raise InputError("--store", f"{self.path}: table {table} lacks {sorted(set(columns) - have)}")
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("PRAGMA journal_mode = WAL")
        db.execute("PRAGMA synchronous = FULL")

    def _write(self, statements):
        """Run ``(sql, params)`` pairs in one IMMEDIATE transaction; return the last cursor's rowcount."""
        db = self._db
        db.execute("BEGIN IMMEDIATE")
        try:
            count = 0
            for sql, params in statements:
                count = db.execute(sql, params).rowcount
            db.execute("COMMIT")
            return count
        except BaseException:
            db.execute("ROLLBACK")
            raise

    # -- writing -----------------------------------------------------------------------------

    def start_run(self, run_id: str, suite: str, suite_digest: str, provenance: dict):
        """Record a new run (status 'running'). ``provenance``: git_commit, git_dirty, versions,
        machine, mitsuba_variant, mitsuba_variant_reason."""
        row = {"run_id": run_id, "suite": suite, "suite_digest": suite_digest, "started_at": utc_now(),
               "ended_at": None, "status": "running", **provenance}
        row["versions"] = json.dumps(row.get("versions"), sort_keys=True)
        row["machine"] = json.dumps(row.get("machine"), sort_keys=True)
        values = [row.get(c) for c in RUN_COLUMNS]
        self._write([(f"INSERT INTO runs ({', '.join(RUN_COLUMNS)}) VALUES ({', '.join('?' * len(RUN_COLUMNS))})",
                      values)])

    def set_run_status(self, run_id: str, status: str, ended: bool):
        """Mark a run 'running' again (resume) or finished ('complete', 'interrupted')."""
        self._write([("UPDATE runs SET status = ?, ended_at = ? WHERE run_id = ?",
                      (status, utc_now() if ended else None, run_id))])

    def add_job(self, run_id: str, job: dict, metrics: dict[str, float]) -> bool:
        """Append one job and its metrics in one transaction. False if the key was already there."""
        row = {**job, "run_id": run_id}
        for key in ("params", "warnings"):
            row[key] = json.dumps(row.get(key), sort_keys=True)
        values = [row.get(c) for c in JOB_COLUMNS]
        db = self._db
        db.execute("BEGIN IMMEDIATE")
        try:
            inserted = db.execute(f"INSERT OR IGNORE INTO jobs ({', '.join(JOB_COLUMNS)}) "
                                  f"VALUES ({', '.join('?' * len(JOB_COLUMNS))})", values).rowcount == 1
            if inserted:
                db.executemany("INSERT INTO metrics (run_id, job_key, name, value) VALUES (?, ?, ?, ?)",
                               [(run_id, row["job_key"], name, _real(value)) for name, value in metrics.items()])
            db.execute("COMMIT")
            return inserted
        except BaseException:
            db.execute("ROLLBACK")
            raise

    # -- reading -----------------------------------------------------------------------------

    def runs(self, suite: str | None = None) -> list[dict]:
        """Every run, newest first, with its job and failure counts."""
        sql = ("SELECT r.*, (SELECT COUNT(*) FROM jobs j WHERE j.run_id = r.run_id) AS jobs, "
               "(SELECT COUNT(*) FROM jobs j WHERE j.run_id = r.run_id AND j.status = 'failed') AS failed "
               "FROM runs r" + (" WHERE r.suite = ?" if suite else "") + " ORDER BY r.started_at DESC, r.run_id DESC")
        return [_run_dict(row) for row in self._query(sql, (suite,) if suite else ())]

    def run(self, run_id: str, field: str = "--run") -> dict:
        """One run's row; `InputError` naming `field` if the store has no such run."""
        rows = self._query("SELECT r.*, (SELECT COUNT(*) FROM jobs j WHERE j.run_id = r.run_id) AS jobs, "
                           "(SELECT COUNT(*) FROM jobs j WHERE j.run_id = r.run_id AND j.status = 'failed') "
                           "AS failed FROM runs r WHERE r.run_id = ?", (run_id,))
        if not rows:
            raise InputError(field, f"no run {run_id!r} in {self.path}")
        return _run_dict(rows[0])

    def job_keys(self, run_id: str) -> set[str]:
        return {r["job_key"] for r in self._query("SELECT job_key FROM jobs WHERE run_id = ?", (run_id,))}

    def results(self, run_id: str, metric_names=()) -> pd.DataFrame:
        """One row per job, ordered by ``job_key``: the job columns and one column per metric
        (in the order first written, `metric_names` first and present even when no job has them),
        with the run-level ``bias_p_run`` and ``bias_detected`` (`run_verdicts`)."""
        self.run(run_id)
        jobs = pd.DataFrame([dict(r) for r in self._query(
            "SELECT * FROM jobs WHERE run_id = ? ORDER BY job_key", (run_id,))], columns=list(JOB_COLUMNS))
        values = pd.DataFrame([dict(r) for r in self._query(
            "SELECT job_key, name, value FROM metrics WHERE run_id = ? ORDER BY rowid", (run_id,))],
            columns=["job_key", "name", "value"])
        wide = values.pivot(index="job_key", columns="name", values="value") if len(values) else pd.DataFrame()
        names = list(dict.fromkeys([*metric_names, *values["name"]]))
        wide = run_verdicts(wide.reindex(columns=names).astype(float))
        out = jobs.merge(wide, left_on="job_key", right_index=True, how="left", suffixes=("_job", ""))
        # the job's own seconds fill the metric for failed jobs, which have no metrics
        if "seconds_job" in out:
            out["seconds"] = out["seconds"].fillna(out.pop("seconds_job").astype(float))
        return out.reset_index(drop=True)

    def _query(self, sql: str, params=()) -> list[sqlite3.Row]:
        self._db.row_factory = sqlite3.Row
        try:
            return self._db.execute(sql, params).fetchall()
        except sqlite3.DatabaseError as exc:
            raise InputError("--store", f"{self.path} cannot be read ({exc})") from None


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values (Holm 1979): family-wise error control for any dependence."""
    p = np.asarray(p, dtype=np.float64)
    order = np.argsort(p)
    m = len(p)
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def holm_levels(p: np.ndarray, alpha: float) -> np.ndarray:
    """The level Holm's step-down applies to each p-value: ``alpha / (m - k + 1)`` for the job of rank
    ``k`` (smallest first) among the rejected ones, and for every other job the level of the step at
    which the procedure stopped, ``alpha / (m - R)`` with ``R`` rejections (the level a job's p-value
    must beat to be the next rejection)."""
    p = np.asarray(p, dtype=np.float64)
    m = len(p)
    rank = np.empty(m, dtype=int)
    rank[np.argsort(p, kind="stable")] = np.arange(m)
    rejected = int(np.sum(holm(p) < alpha))
    return alpha / (m - np.minimum(rank, rejected))


def run_verdicts(metrics: pd.DataFrame, alpha: float = RUN_ALPHA) -> pd.DataFrame:
    """Add ``bias_p_run`` (Holm over the jobs with a finite ``bias_p_sidak`` whose ``variance_finite``
    is not 0), ``bias_detected = bias_p_run < alpha`` (NaN: not tested or not testable) and
    ``bias_mdb_run``: ``bias_mdb`` (at the job's own level `BIAS_ALPHA`) rescaled to the job's
    `holm_levels` level (`metrics.bias.rescale_mdb`; NaN for results stored without the test's shape)."""
    if "bias_p_sidak" not in metrics.columns:
        return metrics
    out = metrics.copy()
    finite = out["variance_finite"] if "variance_finite" in out.columns else pd.Series(np.nan, out.index)
    tested = out["bias_p_sidak"].notna() & (finite != 0)
    out["bias_p_run"] = np.nan
    out.loc[tested, "bias_p_run"] = holm(out.loc[tested, "bias_p_sidak"].to_numpy())
    out["bias_detected"] = np.where(tested, (out["bias_p_run"] < alpha).astype(float), np.nan)
    out["bias_mdb_run"] = np.nan
    shape = ["bias_mdb", "bias_test_joint", "bias_test_rank", "bias_test_dof"]
    if tested.any() and all(c in out.columns for c in shape):
        levels = holm_levels(out.loc[tested, "bias_p_sidak"].to_numpy(), alpha)
        rows = out.loc[tested, shape].to_numpy()
        out.loc[tested, "bias_mdb_run"] = [rescale_mdb(mdb, joint, rank, dof, BIAS_ALPHA, level)
                                           for (mdb, joint, rank, dof), level in zip(rows, levels)]
    return out


def _check_file(path: Path):
    """Refuse anything but a missing path, an empty file or an SQLite file, before SQLite touches it."""
    if not path.exists():
        return
    if not path.is_file():
        raise InputError("--store", f"{path} is not a file")
    with path.open("rb") as f:
        head = f.read(len(SQLITE_MAGIC))
    if not head:
        return
    if head != SQLITE_MAGIC:
        raise InputError("--store", f"{path} is not an SQLite file; refusing to overwrite it")
    try:  # read-only first: a corrupt file must be refused before anything writes to it
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=BUSY_TIMEOUT_MS / 1000)
        try:
            verdict = db.execute("PRAGMA quick_check(1)").fetchone()[0]
            app_id = db.execute("PRAGMA application_id").fetchone()[0]
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            db.close()
    except sqlite3.DatabaseError as exc:
        raise InputError("--store", f"{path} is not a readable SQLite database ({exc}); left untouched") from None
    if verdict != "ok":
        raise InputError("--store", f"{path} is a corrupt SQLite database ({verdict}); left untouched")
    _check_ours(path, app_id, tables)


def _check_ours(path: Path, app_id: int, tables: set[str]):
    if app_id != APPLICATION_ID and tables:
        raise InputError("--store", f"{path} is an SQLite database of something else "
                                    f"(tables {', '.join(sorted(tables))}); refusing to write to it")


def _real(value) -> float | None:
    """SQLite turns NaN into NULL anyway; do it explicitly (reads give NaN back)."""
    value = float(value)
    return None if math.isnan(value) else value


def _run_dict(row: sqlite3.Row) -> dict:
    out = dict(row)
    for key in ("versions", "machine"):
        out[key] = json.loads(out[key]) if out.get(key) else None
    out["git_dirty"] = None if out.get("git_dirty") is None else bool(out["git_dirty"])
    return out
