"""The runner: a suite's jobs on an executor, each result committed to the store as it completes.

1. The suite expands to jobs (suites/suite.py); a resumed run keeps only the
   job keys the store does not have yet.
2. Every reference image the jobs need (exact, ground truth) is read from a
   content-addressed cache beside the store (``cache/exact/…exr``), or else
   computed once, as a task of its own, and cached when it comes back. The
   jobs that need it are submitted with its channels as data (`pool.share`).
3. Workers render and compute the metrics (suites/worker.py) and hand back the
   image's channels; a task carries the text of the scene, profile or medium
   files it reads, so workers need none of the client's files. The client
   alone writes files: each result, as it arrives, becomes the job's EXR
   (``images/RUN_ID/…exr``) and one SQLite transaction, so a SIGKILL loses at
   most the jobs in flight, and memory holds only the results not yet written.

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
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from tqdm import tqdm

from bssrdf_api.errors import InputError
from bssrdf_api.exr import read_exr, readable_exr, write_exr
from bssrdf_api.registry import GROUND_TRUTH
from suites.executors import cpu_count
from suites.jobs import Job, Reference
from suites.store import Store
from suites.suite import Suite
from suites.worker import (compute_reference, describe_error, failed_outcome, input_files, reference_content,
                           run_job)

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


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(eq=False)
class _ReferenceImage:
    """A reference image that jobs need: its place in the cache and the jobs waiting for it."""

    ref: Reference
    path: str | None = None  # in the cache, relative to the store's directory
    error: str | None = None  # why it cannot be had: every job needing it is recorded as failed
    sha256: str | None = None
    data: object = None  # its channels, shared with the pool, while the jobs are submitted
    waiting: list[Job] = field(default_factory=list)


@dataclass
class _Task:
    item: object  # a _ReferenceImage, or (Job, _ReferenceImage | None)
    fn: object
    args: tuple
    losses: int = 0  # how many times a dying worker took it down


class _Tasks:
    """The tasks in flight on a pool, yielded as they complete; on a local pool, those that a dying
    worker took down are resubmitted to a fresh pool, up to `MAX_LOSSES` times each."""

    def __init__(self, pool):
        self.pool = pool
        self._flight: dict = {}  # future -> _Task
        self._unsent: list[_Task] = []  # submitted while the pool was broken

    def submit(self, item, fn, *args):
        self._send(_Task(item, fn, args))

    def _send(self, task: _Task):
        try:
            self._flight[self.pool.submit(task.fn, *task.args)] = task
        except Exception as exc:  # noqa: BLE001 - a broken local pool refuses tasks: the fresh one takes them
            if not self.pool.lost_worker(exc):
                raise
            self._unsent.append(task)

    def completed(self):
        """``(item, outcome)`` for every task, in the order they finish, including tasks submitted meanwhile."""
        while self._flight or self._unsent:
            lost: list[_Task] = []
            done = self._drain(self.pool.wait_any(list(self._flight)), lost)
            if lost or self._unsent:  # the pool is broken: its other futures fail at once; a fresh pool redoes them
                done += self._drain(list(self._flight), lost)
                self._restart(lost + self._unsent)
            yield from done

    def _drain(self, futures, lost: list) -> list:
        return [pair for future in futures for pair in self._outcome(self._flight.pop(future), future, lost)]

    def _restart(self, tasks: list[_Task]):
        self.pool.restart()
        self._unsent = []
        tqdm.write(f"a worker died; restarted the pool and resubmitted {len(tasks)} tasks", file=sys.stderr)
        for task in tasks:
            self._send(task)

    def _outcome(self, task: _Task, future, lost: list):
        try:
            yield task.item, future.result()
        except Exception as exc:  # noqa: BLE001 - a worker died: the pool's error, not the task's
            if self.pool.lost_worker(exc) and task.losses < MAX_LOSSES:
                task.losses += 1
                lost.append(task)
            else:
                yield task.item, failed_outcome(f"worker lost: {describe_error(exc)}")


class _Recorder:
    """Writes each job's image and its row as its outcome arrives: one transaction per job."""

    def __init__(self, store: Store, run_id: str, bar: tqdm):
        self.store, self.run_id, self.bar = store, run_id, bar

    def record(self, job: Job, outcome: dict, reference: _ReferenceImage | None):
        ok = outcome["status"] == "ok"
        path = image_path(self.run_id, job) if ok else None
        if ok:
            write_exr(self.store.root / path, outcome["channels"], outcome["metadata"])
        row = {"job_key": job.key, "scene": job.scene, "profile": job.profile, "medium": job.medium,
               "impl": job.impl, "strategy": job.strategy or "volpath", "spp": job.spp, "seed": job.seed,
               "params": job.params, **{k: outcome[k] for k in ("status", "error", "seconds", "probe_rays",
                                                                 "warnings", "finished_at")},
               "image_path": path, "image_sha256": file_sha256(self.store.root / path) if ok else None,
               "exact_path": reference.path if ok and reference else None,
               "exact_sha256": reference.sha256 if ok and reference else None}
        self.store.add_job(self.run_id, row, outcome["metrics"])
        self.bar.update()
        if not ok:
            self.bar.write(f"failed: {job.key}: {outcome['error']}", file=sys.stderr)


def _reference_images(pending: list[Job], root: Path, pool, tasks: _Tasks) -> dict[Reference, _ReferenceImage]:
    """Every reference the jobs need: read from the cache and shared, or submitted to be computed."""
    images: dict[Reference, _ReferenceImage] = {}
    for ref in dict.fromkeys(job.reference for job in pending if job.reference is not None):
        images[ref] = image = _ReferenceImage(ref)
        try:
            image.path = f"cache/{ref.cache_name(reference_content(ref))}"
        except Exception as exc:  # noqa: BLE001 - every job needing it is recorded as failed
            image.error = f"reference {ref.identity}: {describe_error(exc)}"
            continue
        if readable_exr(root / image.path):  # else missing or damaged: computed again (written atomically)
            image.sha256 = file_sha256(root / image.path)
            image.data = pool.share(read_exr(root / image.path)[0])
        else:
            tasks.submit(image, compute_reference, ref, input_files(ref))
    return images


def _dispatch(job: Job, image: _ReferenceImage | None, tasks: _Tasks, recorder: _Recorder):
    """Submit a job whose reference is at hand, record one whose reference failed, or let it wait."""
    if image is not None and image.error is not None:
        recorder.record(job, failed_outcome(image.error), image)
    elif image is None or image.data is not None:
        tasks.submit((job, image), run_job, job, input_files(job), None if image is None else image.data,
                     tasks.pool.threads)
    else:
        image.waiting.append(job)


def _reference_done(image: _ReferenceImage, outcome: dict, root: Path, tasks: _Tasks, recorder: _Recorder):
    """Cache a computed reference and submit the jobs waiting for it (or record them as failed)."""
    if outcome["status"] == "ok":
        write_exr(root / image.path, outcome["channels"], outcome["metadata"])
        image.sha256 = file_sha256(root / image.path)
        image.data = tasks.pool.share(outcome["channels"])
    else:
        image.error = outcome["error"]
    for job in image.waiting:
        _dispatch(job, image, tasks, recorder)
    image.waiting, image.data = [], None  # the submitted tasks hold the data now


def _execute(pending: list[Job], store: Store, pool, run_id: str, progress: bool):
    """Submit the references and the jobs, and record every job as its outcome arrives."""
    bar = tqdm(total=len(pending), desc=f"run {run_id}", unit="job", disable=not (progress and sys.stderr.isatty()))
    recorder, tasks = _Recorder(store, run_id, bar), _Tasks(pool)
    images = _reference_images(pending, store.root, pool, tasks)
    for job in pending:
        _dispatch(job, images.get(job.reference), tasks, recorder)
    for image in images.values():
        image.data = None  # the submitted tasks hold the data now
    for item, outcome in tasks.completed():
        pool.check_code(outcome)  # a worker that joined a cluster late, with other code, stops the run
        if isinstance(item, _ReferenceImage):
            _reference_done(item, outcome, store.root, tasks, recorder)
        else:
            job, image = item
            recorder.record(job, outcome, image)
    bar.close()
