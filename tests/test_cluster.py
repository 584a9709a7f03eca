"""The runner on a real Dask cluster whose workers share no file system with the client.

The tests start a `dask scheduler` and `dask worker --nthreads 1` processes on
127.0.0.1. Each worker runs in a working directory of its own and in a
private mount namespace (``unshare --mount``) with an empty tmpfs over the
client's folder, so it cannot see the store, the images or the reference
cache: everything it needs must travel as data, and everything it computes
must come back. Every process is started in a session of its own and killed
with its process group when the module's tests end, passed or failed; should
pytest itself be killed, the scheduler stops after 10 idle minutes and the
workers (``--death-timeout``) once they lose it.
"""

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from bssrdf_api.errors import InputError
from bssrdf_bench.cli import main
from metrics.job import METRIC_NAMES
from suites.executors import DaskPool, LocalPool
from suites.jobs import _code_version
from suites.runner import run_suite
from suites.store import Store
from suites.suite import parse_suite

REPO = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")
TIMING = {"seconds", "ttuv", "probe_rays_per_s", "cpu_seconds", "ray_time_share"}  # the only metrics allowed to differ between executors
SUITE = {"name": "cluster", "resolution": [8, 8], "groups": [{
    "scenes": ["plane", "cube.toml"], "implementations": ["reference", "embree"], "profiles": ["gaussian:v=0.01"],
    "strategies": ["mis-uniform/mis/all", "normal/mis/all"], "spp": [16]}]}  # 8 jobs, 2 exact references
START_S = 120  # a process that is not up after this long fails the test (2 shared cores, 8 users)


def _suite(hidden: Path):
    """`SUITE`, whose scene file ``cube.toml`` (the built-in corner) lies in the client's folder."""
    (hidden / "cube.toml").write_text((REPO / "bssrdf_api" / "scenes" / "corner.toml").read_text())
    return parse_suite(SUITE, base=hidden)


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    columns = ["status", "probe_rays", "image_sha256", "exact_sha256"] + [m for m in METRIC_NAMES if m not in TIMING]
    return df.set_index("job_key")[columns].sort_index()


def _can_hide(folder: Path) -> bool:
    """Whether this process may mount a tmpfs over ``folder`` in a private mount namespace."""
    probe = subprocess.run(["unshare", "--mount", "mount", "-t", "tmpfs", "tmpfs", str(folder)],
                           capture_output=True)
    return probe.returncode == 0


class Cluster:
    """A scheduler and workers, real processes, each in its own process group."""

    def __init__(self, root: Path, hidden: Path):
        self.root, self.hidden = root, hidden
        self.scheduler_file = root / "scheduler.json"
        self.procs: dict[str, subprocess.Popen] = {}
        self.client = None

    def start_scheduler(self):
        self._start("scheduler", [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--idle-timeout", "600s", "--scheduler-file", self.scheduler_file], cwd=self.root)
        deadline = time.monotonic() + START_S
        while not self.scheduler_file.exists():
            assert time.monotonic() < deadline and self.procs["scheduler"].poll() is None, self.log("scheduler")
            time.sleep(0.1)
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        from distributed import Client
        self.client = Client(self.address, timeout="60s")  # the test's own view of the scheduler

    def _start(self, name: str, cmd: list, cwd: Path, env: dict | None = None):
        log = open(self.root / f"{name}.log", "w")
        self.procs[name] = subprocess.Popen([str(c) for c in cmd], cwd=cwd, env=env, stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        log.close()

    def log(self, name: str) -> str:
        return (self.root / f"{name}.log").read_text()[-3000:]

    def add_worker(self, name: str, env: dict | None = None, hide: bool = True):
        """A `dask worker` in ``ROOT/name``; with ``hide``, an empty tmpfs covers the client's folder."""
        cwd = self.root / name
        cwd.mkdir()
        worker = [DASK, "worker", "--scheduler-file", self.scheduler_file, "--nthreads", "1", "--host", "127.0.0.1",
                  "--name", name, "--no-dashboard", "--local-directory", cwd, "--death-timeout", "60s"]
        if hide:
            worker = ["unshare", "--mount", "sh", "-c", 'mount -t tmpfs tmpfs "$0" && exec "$@"', self.hidden, *worker]
        self._start(name, worker, cwd=cwd, env=env)
        deadline = time.monotonic() + START_S
        while name not in self.worker_names():
            assert time.monotonic() < deadline and self.procs[name].poll() is None, self.log(name)
            time.sleep(0.2)

    def worker_names(self) -> dict[str, str]:
        """Connected workers: name -> address."""
        workers = self.client.scheduler_info(n_workers=-1)["workers"]
        return {info["name"]: address for address, info in workers.items()}

    def ensure_workers(self, n: int):
        """At least ``n`` connected workers that cannot see the client's folder, and the hash of the
        reference code taken afresh here and on them (others may edit the working tree meanwhile)."""
        while len(self.worker_names()) < n:
            self.add_worker(f"worker-{len(self.procs)}")
        _code_version.cache_clear()
        self.client.run(_code_version.cache_clear)

    def kill(self, name: str):
        """SIGKILL a process and everything in its group (a worker's nanny and its worker process)."""
        proc = self.procs.pop(name)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()

    def close(self):
        if self.client is not None:
            self.client.close()
        for name in list(self.procs):
            self.kill(name)


@pytest.fixture(scope="module")
def hidden(tmp_path_factory) -> Path:
    """The client's folder (a suite's scene file, stores, images, cache), which no worker can see."""
    folder = tmp_path_factory.mktemp("client")
    if not _can_hide(folder):
        pytest.skip("unshare --mount is not permitted here: cannot start workers that lack the client's folder")
    return folder


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, hidden):
    cluster = Cluster(tmp_path_factory.mktemp("cluster"), hidden)
    try:
        cluster.start_scheduler()
        yield cluster
    finally:
        cluster.close()


@pytest.fixture(scope="module")
def pool_results(tmp_path_factory, hidden):
    """The suite on a local process pool of 2: what the cluster must reproduce."""
    store = Store(tmp_path_factory.mktemp("pool") / "s.sqlite")
    summary = run_suite(_suite(hidden), store, LocalPool(2), progress=False)
    return _comparable(store.results(summary.run_id))


def test_workers_without_the_clients_files_give_the_pools_results(cluster, hidden, pool_results):
    """Two workers that see an empty folder where the client's store and the suite's scene file are, in
    other working directories: the run completes and every image (SHA-256 of its EXR, written by the
    client) and every non-timing metric equals the local pool's. A second run reads the references
    from the client's cache and hands them over as data: identical again, the cache untouched."""
    cluster.ensure_workers(2)
    store = Store(hidden / "fresh" / "s.sqlite")
    cached = {}
    for _ in range(2):
        summary = run_suite(_suite(hidden), store, DaskPool(cluster.address), progress=False)
        results = store.results(summary.run_id)
        pd.testing.assert_frame_equal(_comparable(results), pool_results)
        assert all((store.root / path).is_file() for path in results["image_path"])
        cached = cached or {p: p.stat().st_mtime_ns for p in (store.root / "cache" / "exact").glob("*.exr")}
    assert len(cached) == 2 and cached == {p: p.stat().st_mtime_ns for p in cached}
    assert set(map(tuple, cluster.client.run(os.listdir, str(hidden)).values())) == {()}  # workers see none of it
    assert os.getcwd() not in cluster.client.run(os.getcwd).values()


def _kill_when_busy(cluster: Cluster, store: Path, killed: list, run_ended: threading.Event):
    """As soon as a worker holds a task, SIGKILL it (its nanny too), noting how many jobs were committed.

    Not waiting for a first commit: on a loaded machine the 8 small jobs can all finish between two
    looks after it (seen once beside a nightly run, load 6)."""
    while not run_ended.is_set():
        processing = cluster.client.processing()
        busy = [(name, len(processing[a])) for name, a in cluster.worker_names().items() if processing.get(a)]
        if busy:
            try:
                with sqlite3.connect(f"{store.as_uri()}?mode=ro", uri=True) as db:
                    committed = db.execute("SELECT COUNT(*) FROM jobs").fetchone()[0]
            except sqlite3.Error:
                committed = 0
            killed.append((*busy[0], committed))
            cluster.kill(busy[0][0])
            return
        time.sleep(0.01)


def test_a_worker_killed_mid_run_has_its_tasks_rerun_elsewhere(cluster, hidden, pool_results):
    """SIGKILL a worker (and its nanny) that holds tasks, mid-run: the scheduler reruns its tasks on the
    other worker; every job is stored once, as the pool has it."""
    cluster.ensure_workers(2)
    store = Store(hidden / "killed" / "s.sqlite")
    killed: list = []
    run_ended = threading.Event()
    watcher = threading.Thread(target=_kill_when_busy, args=(cluster, store.path, killed, run_ended))
    pool = DaskPool(cluster.address)
    watcher.start()
    try:
        summary = run_suite(_suite(hidden), store, pool, progress=False)
    finally:
        run_ended.set()
        watcher.join()
    assert killed, "the run ended before a worker could be killed in its middle"
    (name, held, committed), = killed
    total = len(pool_results)
    assert committed < total and held >= 1, (committed, held)
    assert name not in cluster.worker_names()
    assert (summary.jobs, summary.failed) == (total, 0)
    pd.testing.assert_frame_equal(_comparable(store.results(summary.run_id)), pool_results)


def test_a_worker_running_other_code_stops_the_run(cluster, hidden, tmp_path, capsys):
    """A worker whose reference code differs by one comment line (a copy of ``reference/`` first on its
    PYTHONPATH). Connected when a run starts: `run` exits 2 with one line naming that worker and the
    difference, and creates no store. Joining after the check (here: the only worker left): its first
    outcome stops the run, naming it, and nothing it computed is stored."""
    cluster.ensure_workers(1)
    late = DaskPool(cluster.address)  # checked while only workers with this code are connected
    other = tmp_path / "other-code"
    shutil.copytree(REPO / "reference", other / "reference", ignore=shutil.ignore_patterns("__pycache__"))
    with open(other / "reference" / "__init__.py", "a") as f:
        f.write("# a change on this worker only\n")
    cluster.add_worker("other-code", env={**os.environ, "PYTHONPATH": str(other)}, hide=False)
    try:
        address = cluster.worker_names()["other-code"]
        refused = hidden / "refused" / "s.sqlite"
        assert main(["run", "smoke", "--scheduler", cluster.address, "--store", str(refused)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"worker {address} runs other code: reference code" in err[0], err
        assert not refused.parent.exists()

        for name in set(cluster.worker_names()) - {"other-code"}:
            cluster.kill(name)
        store = Store(hidden / "late" / "s.sqlite")
        late_joiner = f"worker {address} runs other code: reference code .* joined after the versions"
        with pytest.raises(InputError, match=late_joiner):
            run_suite(_suite(hidden), store, late, progress=False)
        (run,) = store.runs()
        assert (run["status"], run["jobs"]) == ("interrupted", 0)
    finally:
        late.close()
        cluster.kill("other-code")


def test_a_scheduler_without_workers_is_refused(tmp_path, monkeypatch, capsys):
    """No worker joins within the wait (cut to 1 s here): exit 2, one line, no store."""
    monkeypatch.setattr("suites.executors.WORKER_WAIT_S", 1)
    empty = Cluster(tmp_path, hidden=tmp_path)  # a scheduler only
    try:
        empty.start_scheduler()
        store = tmp_path / "no-workers" / "s.sqlite"
        assert main(["run", "smoke", "--scheduler", empty.address, "--store", str(store)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"no worker joined the scheduler at '{empty.address}' within 1 s" in err[0], err
        assert not store.parent.exists()
    finally:
        empty.close()
