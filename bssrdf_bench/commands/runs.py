"""`bssrdf-bench runs`: list the runs in the results store, newest first."""

from __future__ import annotations

import pandas as pd

from bssrdf_bench.options import add_store

HELP = "list the runs in the results store"
COLUMNS = ("run_id", "suite", "status", "jobs", "failed", "started_at", "ended_at", "git_commit", "git_dirty",
           "mitsuba_variant")


def add_arguments(parser):
    add_store(parser)
    parser.add_argument("--suite", help="only runs of this suite")


def run(args) -> int:
    from suites.store import Store

    runs = Store(args.store, create=False).runs(suite=args.suite)
    if not runs:
        print("(no runs)")
        return 0
    table = pd.DataFrame(runs, columns=list(COLUMNS))
    table["git_commit"] = table["git_commit"].str[:10]
    print(table.to_string(index=False))
    return 0
