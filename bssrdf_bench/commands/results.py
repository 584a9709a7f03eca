"""`bssrdf-bench results --run ID|latest`: one row per job, with its job_key and a column per metric."""

from __future__ import annotations

import sys

from bssrdf_bench.options import add_store

HELP = "export the results of one run (one row per job, a column per metric)"


def add_arguments(parser):
    parser.add_argument("--run", required=True, metavar="ID", help="run id (see `bssrdf-bench runs`) or latest")
    add_store(parser)
    parser.add_argument("--csv", action="store_true", help="CSV on stdout instead of a table")


def run(args) -> int:
    from reports.site import resolve_run
    from suites.store import Store

    store = Store(args.store, create=False)
    results = store.results(resolve_run(store, args.run))
    if args.csv:
        results.to_csv(sys.stdout, index=False)
    else:
        print(results.to_string(index=False))
    return 0
