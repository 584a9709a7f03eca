"""The runner on real executors and a real SQLite store: determinism, SIGKILL + resume, concurrency.

Tiny suites (8x8 pixels, 16 spp, reference and embree implementations) keep
these tests to seconds; what they check does not depend on the image size.
"""

import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bssrdf_bench.cli import main
from metrics.flip import flip_map
from metrics.job import METRIC_NAMES
from suites.executors import DaskPool, LocalPool
from suites.jobs import _code_version
from suites.runner import run_suite
from suites.store import Store
from suites.suite import load_suite, parse_suite
from reports.images import row_images
from tests.procs import alive, cpu_seconds, parent_of

REPO = Path(__file__).resolve().parents[1]
TIMING = {"seconds", "ttuv", "probe_rays_per_s", "cpu_seconds", "ray_time_share"}  # the only metrics allowed to differ between executors
DETERMINISTIC = [name for name in METRIC_NAMES if name not in TIMING]

TINY = {"name": "tiny", "resolution": [8, 8], "groups": [{
    "scenes": ["plane", "corner"], "implementations": ["reference", "embree"], "profiles": ["gaussian:v=0.01"],
    "strategies": ["mis-uniform/mis/all", "normal/mis/all"], "spp": [16]}]}

SLOW = """name = "slow"
resolution = [16, 16]
[[groups]]
scenes = ["plane", "sphere", "corner"]
implementations = ["reference"]
profiles = ["gaussian:v=0.01", "skin"]
strategies = ["mis-uniform/mis/all", "mis-pbrt/mis/all"]
spp = [48]
"""


def _cli(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "bssrdf_bench", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _rows(store: Path, sql: str):
    with sqlite3.connect(f"{store.as_uri()}?mode=ro", uri=True) as db:
        return db.execute(sql).fetchall()


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    return df.set_index("job_key")[["status", "probe_rays", "image_sha256", "exact_sha256"] + DETERMINISTIC]


def test_dask_local_cluster_gives_the_same_numbers_as_the_local_pool(tmp_path, capsys):
    """Every job's image (SHA-256 of its EXR) and every non-timing metric are bit-identical on a
    2-process local pool and on a real Dask LocalCluster of 2 workers: seeds come from job keys."""
    suite = parse_suite(TINY)
    local = Store(tmp_path / "local" / "s.sqlite")
    dask = Store(tmp_path / "dask" / "s.sqlite")
    a = run_suite(suite, local, LocalPool(2), progress=False)
    _code_version.cache_clear()  # taken afresh, as the new workers take it (others may edit the tree meanwhile)
    b = run_suite(suite, dask, DaskPool(local=2), progress=False)
    assert (a.jobs, a.failed, b.jobs, b.failed) == (len(suite.jobs), 0, len(suite.jobs), 0)
    pd.testing.assert_frame_equal(_comparable(local.results(a.run_id)), _comparable(dask.results(b.run_id)))
    assert main(["results", "--run", a.run_id, "--csv", "--store", str(local.path)]) == 0
    csv = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert sorted(csv["job_key"]) == sorted(job.key for job in suite.jobs)
    assert set(METRIC_NAMES) <= set(csv.columns)


def test_sigkill_then_resume_completes_the_run_without_duplicates(tmp_path):
    """SIGKILL the runner (and its worker) after two jobs are committed; --resume runs only the
    missing jobs and the run ends with every job exactly once, with all its metrics."""
    suite_file = tmp_path / "slow.toml"
    suite_file.write_text(SLOW)
    store = tmp_path / "s.sqlite"
    total = len(load_suite(suite_file).jobs)
    proc = _cli("run", str(suite_file), "--store", str(store), "--workers", "1", start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if store.exists() and _rows(store, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'jobs'")[0][0]:
            if _rows(store, "SELECT COUNT(*) FROM jobs")[0][0] >= 2:
                break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    (run_id, status), = _rows(store, "SELECT run_id, status FROM runs")
    done = _rows(store, "SELECT COUNT(*) FROM jobs")[0][0]
    assert status == "running" and 2 <= done < total

    resumed = _cli("run", str(suite_file), "--store", str(store), "--resume", run_id, "--workers", "1", "--json")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    summary = json.loads(out)
    assert (summary["run_id"], summary["jobs"], summary["failed"]) == (run_id, total, 0)
    assert _rows(store, "SELECT COUNT(*), COUNT(DISTINCT job_key) FROM jobs")[0] == (total, total)
    assert _rows(store, "SELECT COUNT(*) FROM metrics")[0][0] == total * len(METRIC_NAMES)
    assert _rows(store, "SELECT status FROM runs")[0][0] == "complete"


def test_two_concurrent_runs_complete_correctly(tmp_path):
    """Two runners writing to one store at the same time (WAL, busy timeout): both runs complete,
    with identical numbers, and the database passes SQLite's integrity check."""
    suite_file = tmp_path / "slow.toml"
    suite_file.write_text(SLOW.replace("[16, 16]", "[8, 8]").replace('"skin"', '"gaussian:v=0.02"'))
    store = tmp_path / "s.sqlite"
    procs = [_cli("run", str(suite_file), "--store", str(store), "--workers", "1", "--json") for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    runs = [json.loads(out)["run_id"] for out, _ in outs]
    assert runs[0] != runs[1]
    assert _rows(store, "PRAGMA integrity_check")[0][0] == "ok"
    s = Store(store, create=False)
    first, second = (_comparable(s.results(r)) for r in runs)
    assert len(first) == len(load_suite(suite_file).jobs)
    pd.testing.assert_frame_equal(first, second)


def test_a_failing_job_is_recorded_and_the_others_go_on(tmp_path):
    """A scene file that disappears after the suite was loaded: its jobs are recorded as failed,
    with the error, and every other job completes."""
    scene = tmp_path / "gone.toml"
    scene.write_text((REPO / "bssrdf_api" / "scenes" / "corner.toml").read_text())
    suite = parse_suite({**TINY, "groups": [{**TINY["groups"][0], "scenes": ["gone.toml", "plane"],
                                              "implementations": ["reference"], "compare": "none"}]},
                        base=tmp_path)
    scene.unlink()
    store = Store(tmp_path / "s.sqlite")
    summary = run_suite(suite, store, LocalPool(1), progress=False)
    df = store.results(summary.run_id)
    failed = df[df["status"] == "failed"]
    assert summary.failed == 2 and set(failed["scene"]) == {"gone.toml"}
    assert failed["error"].str.contains("gone.toml").all()
    assert (df.loc[df["scene"] == "plane", "status"] == "ok").all()


def test_each_stored_image_carries_the_flip_map_of_its_metric(tmp_path):
    """The runner stores the HDR-FLIP map it took the job's ``flip`` from (EXR channel ``flip``), the
    map the report would compute from the stored image and reference, bit for bit."""
    store = Store(tmp_path / "s.sqlite")
    results = store.results(run_suite(parse_suite(TINY), store, LocalPool(1), progress=False).run_id)
    for _, row in results.iterrows():
        im = row_images(store.root, row)
        assert im.flip is not None and np.array_equal(im.flip, np.where(im.mask, flip_map(im.mean, im.ref, im.mask), 0))
        assert abs(im.flip[im.mask].mean() - row["flip"]) <= 1e-6 * row["flip"]


def _spawned_workers(parent: int) -> list[int]:
    """Process-pool workers of ``parent`` (not multiprocessing's resource tracker)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or parent_of(int(entry.name)) != parent:
            continue
        try:
            if b"spawn_main" in (entry / "cmdline").read_bytes():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def test_a_worker_killed_mid_run_is_replaced_and_no_job_is_lost(tmp_path):
    """SIGKILL one pool worker (as a native crash or the OOM killer would) after a job is committed:
    the runner restarts the pool, resubmits what the dead pool held, and every job completes."""
    suite_file = tmp_path / "slow.toml"
    suite_file.write_text(SLOW)
    store = tmp_path / "s.sqlite"
    proc = _cli("run", str(suite_file), "--store", str(store), "--workers", "2", "--json")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if store.exists() and _rows(store, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'jobs'")[0][0]:
            if _rows(store, "SELECT COUNT(*) FROM jobs")[0][0] >= 1 and _spawned_workers(proc.pid):
                break
        time.sleep(0.02)
    victim = _spawned_workers(proc.pid)[0]
    os.kill(victim, signal.SIGKILL)
    out, err = proc.communicate(timeout=300)
    total = len(load_suite(suite_file).jobs)
    assert proc.returncode == 0, err
    assert "a worker died" in err
    assert (json.loads(out)["jobs"], json.loads(out)["failed"]) == (total, 0)


LONG = """name = "long"
resolution = [64, 64]
[[groups]]
scenes = ["sphere"]
implementations = ["reference"]
profiles = ["skin"]
strategies = ["mis-uniform/mis/all", "mis-pbrt/mis/all"]
spp = [4096]
"""  # two jobs of a few minutes each on this VM


def _gone(pids: list[int], timeout: float) -> bool:
    """Whether every process in ``pids`` has exited within ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(alive(pid) for pid in pids):
            return True
        time.sleep(0.05)
    return False


def _busy_workers(proc, timeout: float = 120.0) -> list[int]:
    """The runner's two pool workers once both are past their imports and rendering."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        workers = _spawned_workers(proc.pid)
        if len(workers) == 2 and all(cpu_seconds(pid) > 3.0 for pid in workers):
            return workers
        time.sleep(0.1)
    raise TimeoutError("the runner's workers did not start rendering")


def _kill_all(proc, pids: list[int]):
    for pid in [proc.pid, *pids]:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    proc.communicate()


def test_sigterm_marks_the_run_interrupted_and_stops_its_workers(tmp_path):
    """SIGTERM (a scheduler's or `kill`'s stop) is Ctrl-C's path: exit 143 within seconds, not after
    the running jobs (minutes each), the run 'interrupted' (so --resume finishes it), and no pool
    worker left running its job."""
    suite_file = tmp_path / "long.toml"
    suite_file.write_text(LONG)
    store = tmp_path / "s.sqlite"
    proc = _cli("run", str(suite_file), "--store", str(store), "--workers", "2")
    workers = []
    try:
        workers = _busy_workers(proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 143 and "terminated" in err, err
        assert _rows(store, "SELECT status FROM runs")[0][0] == "interrupted"
        assert _gone(workers, timeout=10)
    finally:
        _kill_all(proc, workers)


def test_workers_stop_when_their_runner_is_killed(tmp_path):
    """SIGKILL of the runner alone (no handler runs): its workers are sent SIGTERM by the kernel
    (PR_SET_PDEATHSIG) instead of running on as orphans."""
    suite_file = tmp_path / "long.toml"
    suite_file.write_text(LONG)
    proc = _cli("run", str(suite_file), "--store", str(tmp_path / "s.sqlite"), "--workers", "2")
    workers = []
    try:
        workers = _busy_workers(proc)
        proc.kill()
        proc.communicate(timeout=30)
        assert _gone(workers, timeout=10)
    finally:
        _kill_all(proc, workers)


def _threads_started_by_flip() -> int:
    """In a pool worker: the threads this process gained by computing one HDR-FLIP map."""
    before = len(os.listdir("/proc/self/task"))
    ref = np.random.default_rng(0).exponential(size=(32, 32, 3))
    flip_map(ref * 1.1, ref, np.ones((32, 32), bool))
    return len(os.listdir("/proc/self/task")) - before


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs /proc and two cores (one core gives OpenMP a single thread anyway)")
def test_pool_workers_run_openmp_on_their_share_of_the_cores():
    # Left to itself, FLIP's OpenMP starts a thread per core in each worker, spinning on the cores
    # the other workers render on (1.6x the wall time of a 58-job suite, 2 workers).
    pool = LocalPool(2, threads=1)
    try:
        assert pool.submit(_threads_started_by_flip).result() == 0
    finally:
        pool.close()
