"""`bssrdf-bench report RUN_ID --out DIR`: write a run's static HTML report (and test it against a baseline)."""

from __future__ import annotations

import sys

from bssrdf_bench.options import add_store, existing_parent, existing_path

DEFAULT_BENCHMARKS = ".benchmarks"

HELP = "write the HTML report of a run, optionally with the regressions against a baseline run"
EXIT_REGRESSION = 1    # a correctness regression (images, bias, variance, error, NaN, failed job): fails at once
EXIT_PERFORMANCE = 3   # only a persistent performance regression (reports.perf_history)


def add_arguments(parser):
    parser.add_argument("run_id", metavar="RUN_ID", help="the run to report, or 'latest' (newest run, see --suite)")
    parser.add_argument("--out", required=True, help="directory of the site (replaced as a whole)")
    add_store(parser)
    parser.add_argument("--suite", help="with RUN_ID 'latest': the newest run of this suite")
    parser.add_argument("--baseline", help="run to compare with: a run id, or 'previous' (the suite's run before this one)")
    parser.add_argument("--benchmarks", default=None,
                        help=f"pytest-benchmark autosave directory (default {DEFAULT_BENCHMARKS}, when there is one)")
    parser.add_argument("--fit", action="append", metavar="JSON",
                        help="profile-fit / model-error JSON summary to show (repeatable; "
                             "default: <store dir>/profile-fit/*.json)")
    parser.add_argument("--alpha", type=float, default=0.01,
                        help="family-wise false-positive rate of the regression tests (default 0.01)")
    parser.add_argument("--persist", type=int, default=2, metavar="N",
                        help="benchmark sessions in a row a performance step must last to fail (default 2)")
    parser.add_argument("--fail-on-regression", action="store_true",
                        help=f"exit {EXIT_REGRESSION} when a correctness regression against the baseline is flagged, "
                             f"else {EXIT_PERFORMANCE} when a performance regression persists")


def run(args) -> int:
    from reports.site import resolve_run, write_site
    from bssrdf_api.errors import InputError
    from suites.store import Store
    from reports.perf_history import Rule

    if not 0 < args.alpha < 1:
        raise InputError("--alpha", f"must be in (0, 1), got {args.alpha}")
    if args.persist < 1:
        raise InputError("--persist", f"must be at least 1, got {args.persist}")
    rule = Rule(persist=args.persist)
    benchmarks = DEFAULT_BENCHMARKS if args.benchmarks is None else existing_path("--benchmarks", args.benchmarks, "folder")
    for path in args.fit or ():
        existing_path("--fit", path)
    existing_parent("--out", args.out)
    run_id = args.run_id
    if run_id == "latest":
        store = Store(args.store, create=False)
        try:
            run_id = resolve_run(store, run_id, args.suite)
        finally:
            store.close()
    index, comparison = write_site(args.store, run_id, args.out, baseline=args.baseline,
                                   benchmarks_dir=benchmarks, fit_files=args.fit, alpha=args.alpha,
                                   perf_rule=rule)
    if comparison is None:
        print(f"run {run_id}: no baseline" + (" (no earlier run of its suite)" if args.baseline == "previous" else ""))
    else:
        regressions = comparison.regressions
        print(f"run {run_id}: {len(comparison.changes)} tests against the baseline, {len(regressions)} regressions "
              f"(family-wise alpha {comparison.alpha:g})")
        for c in regressions:
            print(f"  REGRESSION {c.quantity}: {c.subject}: {c.old:.4g} -> {c.new:.4g} ({c.test}, p = {c.p:.3g})")
    perf = performance_lines(benchmarks, rule)
    print(index)
    correctness = len(comparison.regressions) if comparison is not None else 0
    if args.fail_on_regression and (correctness or perf):
        print(f"bssrdf-bench report: {correctness} correctness regressions flagged, {perf} persistent performance "
              "regressions", file=sys.stderr)
        return EXIT_REGRESSION if correctness else EXIT_PERFORMANCE
    return 0


def performance_lines(benchmarks_dir, rule) -> int:
    """Print the performance judgment of the benchmark sessions; return how many regressions fail the night."""
    from reports.perf_history import failing, judge_directory

    entries, sessions = judge_directory(benchmarks_dir, rule)
    flagged = [e for e in entries if e.verdict in ("regression", "slower")]
    print(f"performance: {len(entries)} series over {sessions} benchmark sessions, {len(flagged)} slower, "
          f"{len(failing(entries))} persistent regressions")
    for e in flagged:
        kind = "PERFORMANCE REGRESSION" if e.fails else "slower (not failed)"
        print(f"  {kind} {e.subject} ({e.rule}): {e.level:.4g} -> {e.values[-1]:.4g} ({e.change:+.1%}; {e.text})")
    return len(failing(entries))
