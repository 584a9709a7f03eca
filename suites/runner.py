"""The runner: a suite's jobs on an executor, each result committed to the store as it completes.

1. The suite expands to jobs (suites/suite.py); a resumed run keeps only the
   job keys the store does not have yet.
2. Every reference image the jobs need (exact, ground truth) is computed once,
   as a task of its own, into a content-addressed cache beside the store
   (``cache/exact/…exr``); jobs that need it are submitted when it is there.
3. Workers render, write the job's EXR (``images/RUN_ID/…exr``) and compute the
   metrics (suites/worker.py); the parent process alone writes to SQLite, one
   transaction per job, so a SIGKILL loses at most the jobs in flight.

A job's own errors are caught in the worker and recorded. A worker process
that dies (a segfault, an abort in a native library, the OOM killer) breaks a
local pool: the pool is restarted and every task it held is resubmitted, up to
`MAX_LOSSES` times, after which the task is recorded as failed ("worker lost").
Dask reschedules such tasks itself (and reports KilledWorker when it gives up).
"""

from __future__ import annotations

import hashlib
import platform
import secrets
import subprocess
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from tqdm import tqdm

from bssrdf_api.exr import readable_exr
from bssrdf_api.errors import InputError
from suites.executors import cpu_count
from bssrdf_api.registry import GROUND_TRUTH
from suites.jobs import Job, Reference
from suites.store import Store
from suites.suite import Suite
from suites.worker import describe_error, failed_outcome, reference_content, run_job, run_reference

MAX_LOSSES = 2  # a task in flight when a worker dies is resubmitted this many times, then recorded as failed
VERSIONED_PACKAGES = ("bssrdf-bench", "numpy", "scipy", "embreex", "mitsuba", "drjit", "OpenEXR", "scikit-image",
                      "pandas", "dask", "distributed", "tqdm")


@dataclass(frozen=True)
class RunSummary:
    run_id: str
    jobs: int
    failed: int
    store: Path


def new_run_id(suite: str) -> str:
    """``YYYYMMDD-HHMMSS-SUITE-xxxxxx``: sortable, unique across concurrent runs."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return f"{stamp}-{suite}-{secrets.token_hex(3)}"


def image_path(run_id: str, job: Job) -> str:
    """Where a job's EXR lives, relative to the store's directory."""
    return f"images/{run_id}/{hashlib.sha256(job.key.encode()).hexdigest()[:24]}.exr"


def provenance(suite: Suite) -> dict:
    """What the runs table records about the code and the machine."""
    root = Path(__file__).resolve().parents[1]
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain")
    versions = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    machine = {"node": platform.node(), "platform": platform.platform(), "machine": platform.machine(),
               "processor": platform.processor(), "cpus": cpu_count()}
    variant, reason = None, "the suite has no mitsuba jobs"
    if any(job.impl in GROUND_TRUTH for job in suite.jobs):
        try:
            from impl_mitsuba.variant import choose_variant
            variant, reason = choose_variant()
        except Exception as exc:  # noqa: BLE001 - recorded; the mitsuba jobs then fail with their own error
            reason = f"variant selection failed: {describe_error(exc)}"
    return {"git_commit": commit, "git_dirty": None if status is None else int(bool(status.strip())),
            "versions": versions, "machine": machine, "mitsuba_variant": variant, "mitsuba_variant_reason": reason}


def _git(root: Path, *args) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _cost(job: Job) -> int:
    """Rough relative cost, to start the longest jobs first (better load balance at the end)."""
    w, h = job.resolution or (64, 64)
    return job.spp * w * h * (4 if job.impl in GROUND_TRUTH else 1)


def run_suite(suite: Suite, store: Store, pool, resume: str | None = None, progress: bool = True) -> RunSummary:
    """Run (or resume) ``suite`` on ``pool`` (suites/executors.py), recording into ``store``.

    Returns the run's id and its job and failure counts. The pool is closed on
    return. On KeyboardInterrupt (or any error of the runner itself) the run is
    marked 'interrupted' and can be resumed with its id.
    """
    if resume is not None:
        try:
            run = store.run(resume)
        except InputError as exc:
            raise InputError("--resume", exc.problem) from None
        if run["suite"] != suite.name or run["suite_digest"] != suite.digest:
            raise InputError("--resume", f"run {resume} was started with suite {run['suite']!r}, whose jobs "
                                         f"differ from those of {suite.name!r} ({suite.source}); "
                                         "resume it with the suite it was started with")
        run_id, done = resume, store.job_keys(resume)
        store.set_run_status(run_id, "running", ended=False)
    else:
        run_id, done = new_run_id(suite.name), set()
        store.start_run(run_id, suite.name, suite.digest, provenance(suite))
    pending = sorted((job for job in suite.jobs if job.key not in done), key=_cost, reverse=True)
    try:
        _execute(pending, store, pool, run_id, progress)
    except BaseException:
        pool.close(cancel=True)
        store.set_run_status(run_id, "interrupted", ended=True)
        print(f"run {run_id} interrupted; finish it with: "
              f"bssrdf-bench run {suite.source} --store {store.path} --resume {run_id}", file=sys.stderr)
        raise
    pool.close()
    store.set_run_status(run_id, "complete", ended=True)
    run = store.run(run_id)
    return RunSummary(run_id, run["jobs"], run["failed"], store.path)


def _execute(pending: list[Job], store: Store, pool, run_id: str, progress: bool):
    root = store.root
    ref_paths: dict[Reference, str] = {}
    ref_errors: dict[Reference, str] = {}
    for job in pending:
        ref = job.reference
        if ref is not None and ref not in ref_paths and ref not in ref_errors:
            try:
                ref_paths[ref] = f"cache/{ref.cache_name(reference_content(ref))}"
            except Exception as exc:  # noqa: BLE001 - every job needing it is recorded as failed
                ref_errors[ref] = f"reference {ref.identity}: {describe_error(exc)}"

    bar = tqdm(total=len(pending), desc=f"run {run_id}", unit="job", disable=not (progress and sys.stderr.isatty()))

    def record(job: Job, outcome: dict):
        ok = outcome["status"] == "ok"
        ref = job.reference
        row = {"job_key": job.key, "scene": job.scene, "profile": job.profile, "medium": job.medium,
               "impl": job.impl, "strategy": job.strategy or "volpath", "spp": job.spp, "seed": job.seed,
               "params": job.params, **{k: outcome.get(k) for k in ("status", "error", "seconds", "probe_rays",
                                                                      "image_sha256", "exact_sha256", "warnings",
                                                                      "finished_at")},
               "image_path": image_path(run_id, job) if ok else None,
               "exact_path": ref_paths.get(ref) if ok and ref is not None else None}
        store.add_job(run_id, row, outcome.get("metrics", {}))
        bar.update()
        if not ok:
            bar.write(f"failed: {job.key}: {outcome['error']}", file=sys.stderr)

    futures: dict = {}  # future -> ("ref", Reference) | ("job", Job)
    waiting: dict[Reference, list[Job]] = {}
    losses: dict = {}  # item -> how many times a dying worker took it down

    def submit(kind: str, item):
        if kind == "ref":
            futures[pool.submit(run_reference, item, str(root / ref_paths[item]))] = ("ref", item)
            return
        ref = item.reference
        ref_abs = None if ref is None else str(root / ref_paths[ref])
        futures[pool.submit(run_job, item, str(root / image_path(run_id, item)), ref_abs, pool.threads)] = ("job", item)

    def finish(kind: str, item, future, retry: list):
        try:
            outcome = future.result()
        except Exception as exc:  # noqa: BLE001 - a worker died: the pool's error, not the job's
            if pool.lost_worker(exc) and losses.get(item, 0) < MAX_LOSSES:
                losses[item] = losses.get(item, 0) + 1
                retry.append((kind, item))
                return
            outcome = failed_outcome(f"worker lost: {describe_error(exc)}")
        if kind == "job":
            record(item, outcome)
        elif outcome["status"] == "ok":
            for job in waiting.pop(item):
                submit("job", job)
        else:
            for job in waiting.pop(item):
                record(job, failed_outcome(outcome["error"]))

    for ref, rel in ref_paths.items():
        if not readable_exr(root / rel):  # missing, or damaged: rendered again (written atomically)
            submit("ref", ref)
            waiting[ref] = []
    for job in pending:
        ref = job.reference
        if ref in ref_errors:
            record(job, failed_outcome(ref_errors[ref]))
        elif ref in waiting:
            waiting[ref].append(job)
        else:
            submit("job", job)
    while futures:
        retry: list = []
        for future in pool.wait_any(list(futures)):
            finish(*futures.pop(future), future, retry)
        if retry:  # the pool is broken: its other futures fail at once; then a fresh pool redoes them
            for future in list(futures):
                finish(*futures.pop(future), future, retry)
            pool.restart()
            bar.write(f"a worker died; restarted the pool and resubmitted {len(retry)} tasks", file=sys.stderr)
            for kind, item in retry:
                submit(kind, item)
    bar.close()
