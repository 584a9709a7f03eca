"""`bssrdf-bench results --run ID`: one row per job, with its job_key and a column per metric."""

from __future__ import annotations

import sys

HELP = "export the results of one run (one row per job, a column per metric)"
DEFAULT_STORE = "results/bssrdf.sqlite"


def add_arguments(parser):
    parser.add_argument("--run", required=True, metavar="ID", help="run id (see `bssrdf-bench runs`)")
    parser.add_argument("--store", default=DEFAULT_STORE, help=f"SQLite results store (default {DEFAULT_STORE})")
    parser.add_argument("--csv", action="store_true", help="CSV on stdout instead of a table")


def run(args) -> int:
    from suites.store import Store

    results = Store(args.store, create=False).results(args.run)
    if args.csv:
        results.to_csv(sys.stdout, index=False)
    else:
        print(results.to_string(index=False))
    return 0
