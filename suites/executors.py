"""Where jobs run: a local process pool, or Dask distributed. Both offer submit / share / wait_any / close.

Jobs are pure functions of their identity (seeds come from the job key), so
the executor and the number of workers change only the time, never a number.
Tasks take data, not paths: what a task needs from the client (a reference
image) is handed over with `share`, and a task's result comes back to the
client, which alone writes files; the workers need no file system in common
with it.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import logging
import multiprocessing
import os
import signal
import sys
from concurrent.futures.process import BrokenProcessPool

from bssrdf_api.errors import InputError
from suites.versions import code_versions, version_difference

WORKER_WAIT_S = 60  # how long a run waits for the first worker of a Dask cluster


def cpu_count() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _worker_init(parent: int, threads: int):
    """Workers leave Ctrl-C to the parent, which records the run as interrupted and stops the pool; on
    Linux a worker is also sent SIGTERM when its parent dies, however it died (no orphaned jobs). The
    signal comes when the *thread* that spawned the worker ends: `LocalPool` is driven from one
    long-lived thread (the runner's). A parent already gone when this runs: the worker exits.

    OpenMP (FLIP's, in every job's metrics) gets the job's ``threads`` too, before any library loads
    it: left to itself it starts a thread per core in every worker, and those spin-wait between
    calls on the cores the other workers render on (a 58-job suite, 2 workers: 1.6x the wall time;
    Dask's nanny sets ``OMP_NUM_THREADS=1`` for the same reason)."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:
            os._exit(1)


class LocalPool:
    """``concurrent.futures.ProcessPoolExecutor`` over ``workers`` spawned processes (default: every core),
    each job with ``threads`` ray-engine threads (default: cores / workers).

    Processes are spawned, not forked: the parent may hold SQLite handles and
    threads, and Dr.Jit (Mitsuba) is not fork-safe.
    """

    def __init__(self, workers: int | None = None, threads: int | None = None):
        self.workers = workers or cpu_count()
        self.threads = threads or max(1, cpu_count() // self.workers)  # ray-engine threads per job
        self._pool = self._new_pool()

    def _new_pool(self):
        return cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_worker_init, initargs=(os.getpid(), self.threads))

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    @staticmethod
    def share(value):
        """``value`` as a task argument: sent with each task (the pool's workers are this machine's)."""
        return value

    @staticmethod
    def check_code(outcome: dict):
        """Nothing to check: the pool's processes run this installation."""

    @staticmethod
    def lost_worker(exc: BaseException) -> bool:
        """Whether a task failed because a worker process died (the pool is then broken)."""
        return isinstance(exc, BrokenProcessPool)

    def restart(self):
        """A fresh pool after a worker died (a broken pool accepts no more tasks)."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def wait_any(self, futures):
        return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done

    def close(self, cancel: bool = False):
        """Wait for the tasks to finish, or (``cancel``) drop the queued ones and stop the running ones."""
        if cancel:  # the executor's own process table (Python 3.14 has `terminate_workers` for this)
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                process.terminate()
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)

    def describe(self) -> str:
        return f"local pool, {self.workers} workers"


def _value(value):
    """A task whose result is ``value``: client data that Dask can recreate if a worker dies."""
    return value


class DaskPool:
    """Dask distributed: an existing scheduler at ``address``, or a new ``LocalCluster`` of ``local`` workers.

    Each Dask worker runs one job at a time with one ray-engine thread (give
    workers ``--nthreads 1`` on a cluster). Workers need the client's Python
    packages, not its files. On connecting, the pool waits up to
    `WORKER_WAIT_S` for a worker and refuses workers whose `code_versions`
    differ from the client's (`InputError` on ``--scheduler``); a worker that
    joins later is refused by `check_code` with its first outcome.
    """

    threads = 1

    def __init__(self, address: str | None = None, local: int | None = None):
        from distributed import Client, LocalCluster
        self._cluster = None
        if local is not None:
            self._cluster = LocalCluster(n_workers=local, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
            self.workers = local
        else:
            try:
                self._client = Client(address, timeout="30s")
            except (OSError, ValueError, TimeoutError) as exc:
                raise InputError("--scheduler", f"cannot reach a Dask scheduler at {address!r} ({exc})") from None
            try:
                self._client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                self._client.close()
                raise InputError("--scheduler", f"no worker joined the scheduler at {address!r} "
                                                f"within {WORKER_WAIT_S} s") from None
            self.workers = sum(self._client.nthreads().values())
        self.address = self._client.scheduler.address
        self._check_versions()

    def _check_versions(self):
        """Stop unless every worker runs the client's `code_versions` (results must be reproducible)."""
        self._versions = code_versions()
        for worker, theirs in sorted(self._client.run(code_versions, on_error="return").items()):
            problem = (f"cannot report its versions ({type(theirs).__name__}: {theirs})"
                       if isinstance(theirs, BaseException) else version_difference(theirs, self._versions))
            if problem:
                self.close()
                raise InputError("--scheduler", f"worker {worker} runs other code: {problem}")

    def check_code(self, outcome: dict):
        """Stop the run (`InputError`) if ``outcome`` was computed with other code than the client's:
        a worker that joined after the check (`suites.worker.computed_by`)."""
        problem = version_difference(outcome.get("versions", self._versions), self._versions)
        if problem:
            raise InputError("--scheduler", f"worker {outcome['worker']} runs other code: {problem} "
                                            "(it joined after the versions were checked)")

    def submit(self, fn, *args):
        return self._client.submit(fn, *args, pure=False)

    def share(self, value):
        """``value`` as a task argument: sent once, as a task of its own, for workers to fetch when their
        tasks need it. Not `Client.scatter`: scattered data is lost for good with its worker, while a
        task's result is recomputed elsewhere."""
        return self._client.submit(_value, value, pure=False)

    def wait_any(self, futures):
        from distributed import wait
        return wait(list(futures), return_when="FIRST_COMPLETED").done

    @staticmethod
    def lost_worker(exc: BaseException) -> bool:
        return False  # Dask has already retried the task on other workers

    def close(self, cancel: bool = False):
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self) -> str:
        kind = "Dask LocalCluster" if self._cluster is not None else "Dask scheduler"
        return f"{kind} {self.address}, {self.workers} workers"
