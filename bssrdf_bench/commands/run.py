"""`bssrdf-bench run SUITE`: run a suite into the results store, then write its report."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from bssrdf_bench.options import add_store
from bssrdf_api.errors import InputError

HELP = "run a suite (smoke, nightly, stability, perf, or a suite file) into the results store"


def add_arguments(parser):
    parser.add_argument("suite", metavar="SUITE", help="built-in suite name or suite TOML file")
    add_store(parser)
    parser.add_argument("--resume", metavar="RUN_ID", help="complete an interrupted run: only its missing jobs run")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", help="run on the Dask scheduler at ADDR (tcp://host:8786)")
    where.add_argument("--dask-local", metavar="N", type=int, help="run on a new Dask LocalCluster of N workers")
    where.add_argument("--workers", metavar="N", type=int, help="local process pool size (default: every core)")
    parser.add_argument("--no-report", action="store_true",
                        help="do not write the run's report (`make nightly` writes its own, against the previous run)")
    parser.add_argument("--json", action="store_true",
                        help='print one JSON object {"run_id", "jobs", "failed", "broken", "store", "report"} at the end')


def _check(args):
    for name in ("dask_local", "workers"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError(f"--{name.replace('_', '-')}", f"must be at least 1, got {value}")


def _pool(args):
    if args.scheduler or args.dask_local:
        from suites.executors import DaskPool
        return DaskPool(address=args.scheduler, local=args.dask_local)
    from suites.executors import LocalPool
    return LocalPool(args.workers)


def _report(store_path: Path, run_id: str) -> str | None:
    """The run's report beside the store, or None (with the reason on stderr) if it fails."""
    out_dir = store_path.parent / "reports" / run_id
    try:
        from reports.site import write_report
        path = write_report(store_path, run_id, out_dir, baseline=None)
    except Exception as exc:  # noqa: BLE001 - the results are stored; a report failure must not hide the run id
        print(f"bssrdf-bench run: report not written: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None
    return str(path or out_dir)


def broken(results):
    """Which jobs' images are broken (NaN or Inf pixels where the reference is finite): failures."""
    counts = [results[c].fillna(0) for c in ("broken_nan", "broken_inf") if c in results]
    return sum(counts, results["job_key"].map(lambda _: 0)) > 0


def summary_table(results) -> str:
    """Per (impl, strategy): job count, failures (broken images among them) and the mean of the main metrics."""
    if results.empty:
        return "(no jobs)"
    bad = broken(results)
    results = results.assign(broken=bad, failed=results["status"].eq("failed") | bad)
    table = results.groupby(["impl", "strategy"], dropna=False).agg(
        jobs=("job_key", "size"), failed=("failed", "sum"), broken=("broken", "sum"),
        variance_mean=("variance_mean", "mean"),
        relmse=("relmse", "mean"), ssim=("ssim", "mean"), bias_detected=("bias_detected", "sum"),
        seconds=("seconds", "sum"))
    return table.to_string(float_format=lambda v: f"{v:.4g}")


def run(args) -> int:
    from suites.runner import run_suite
    from suites.store import Store
    from suites.suite import load_suite

    suite = load_suite(args.suite)
    _check(args)
    if args.resume:
        reader = Store(args.store, create=False)  # a run to resume must exist: create nothing otherwise
        reader.run(args.resume, field="--resume")
        reader.close()
    pool = _pool(args)  # on a cluster, refused unless every worker runs this code (suites/versions.py)
    try:
        store = Store(args.store)
        if not args.json:
            print(f"suite {suite.name}: {len(suite.jobs)} jobs on {pool.describe()}, store {store.path}")
            for cell in suite.not_applicable:
                print(f"not applicable: {cell}")
        summary = run_suite(suite, store, pool, resume=args.resume)
    finally:
        pool.close()
    report = None if args.no_report else _report(store.path, summary.run_id)
    results = store.results(summary.run_id)
    n_broken = int(broken(results).sum()) if len(results) else 0
    if args.json:
        print(json.dumps({"run_id": summary.run_id, "jobs": summary.jobs, "failed": summary.failed,
                          "broken": n_broken, "store": str(store.path), "report": report}))
    else:
        if report is None:
            print(summary_table(results))
        print(f"{summary.jobs} jobs, {summary.failed + n_broken} failed"
              + (f" ({n_broken} broken: NaN/Inf pixels)" if n_broken else "") + f"; results in {store.path}"
              + (f", report {report}" if report else "" if args.no_report else " (no report, see above)"))
        print(summary.run_id)
    store.close()
    return 1 if summary.failed or n_broken else 0
