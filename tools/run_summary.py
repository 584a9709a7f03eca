"""A run's outcome as a short Markdown page: what a measured figure in the docs is backed by.

    .venv/bin/python -m tools.run_summary RUN_ID [--store results/bssrdf.sqlite] [--groups 5] [--claims]

Prints the run's commit, wall time, the wall time of each suite group and of its first
`--groups` groups together (the jobs they share with an older suite), failed jobs, the run-level
bias alarms by strategy, scene and profile (with the p-value range), the broken jobs (counted
among the failed), and the jobs not testable by reason (`metrics.verdict`); with ``--claims`` also
the report's claims, one row per claim (verdict, sentence, numbers). The output is committed under
``docs/measured/``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd

from metrics.bias import SKEWNESS_MAX
from metrics.verdict import REASONS, job_verdict
from reports.claims import all_claims
from reports.run_timing import group_times, run_times, suite_groups
from suites.store import Store


def _minutes(seconds: float) -> str:
    return "—" if not math.isfinite(seconds) else f"{int(seconds // 60)} min {seconds % 60:04.1f} s"


def first_groups_span(results: pd.DataFrame, groups: dict[str, str], names: list[str]) -> float:
    """Wall time from the first start to the last end of the jobs of groups `names` (`group_times`
    of them taken as one group)."""
    together = {key: "together" for key, name in groups.items() if name in names}
    return group_times(results, together).get("together", {}).get("wall_s", math.nan)


def summary(store: Store, run_id: str, first: int) -> str:
    run = store.run(run_id)
    results = store.results(run_id)
    groups = suite_groups(run["suite"])
    times = run_times(run, results, groups)
    order = list(dict.fromkeys(groups.values()))
    verdicts = [job_verdict(r) for _, r in results.iterrows()]
    broken = sum(v.kind == "broken" for v in verdicts)
    lines = [f"# Run {run_id}", "",
             f"suite `{run['suite']}`, commit `{run.get('git_commit')}`"
             f"{' (dirty)' if run.get('git_dirty') else ''}, status {run['status']}, "
             f"{len(results)} jobs, {int((results['status'] != 'ok').sum()) + broken} failed ({broken} broken), "
             f"wall time {_minutes(times['wall_s'])}", "", "| group | jobs | wall time | job time |", "|---|---|---|---|"]
    for name, t in times["groups"].items():
        lines.append(f"| {name} | {t['jobs']} | {_minutes(t['wall_s'])} | {_minutes(t['job_s'])} |")
    if order and first:
        names = order[:first]
        lines += ["", f"The first {len(names)} groups ({', '.join(names)}) together: "
                      f"{_minutes(first_groups_span(results, groups, names))} wall time."]
    alarms = results[results["bias_detected"] == 1.0]
    lines += ["", f"## Run-level bias alarms: {len(alarms)}", "",
              "| strategy | scene | profile | spp | jobs | job p-values |", "|---|---|---|---|---|---|"]
    for key, g in alarms.groupby(["strategy", "scene", "profile"]):
        spp = ", ".join(str(int(s)) for s in sorted(g["spp"].unique()))
        p = g["bias_p_sidak"]
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {spp} | {len(g)} | {p.min():.1e} – {p.max():.1e} |")
    skewed = int(((results["bias_skewness"] > SKEWNESS_MAX) & results["bias_p_sidak"].isna()).sum())
    tested = int(results["bias_p_sidak"].notna().sum())
    held = {reason: sum(v.reason == reason for v in verdicts) for reason in REASONS}
    lines += ["", f"Tested for bias: {tested} jobs; not testable: "
                  + ", ".join(f"{n} {reason}" for reason, n in held.items()) + "; "
                  f"median skewness of the skewed ones "
                  f"{np.nanmedian(results.loc[results['bias_skewness'] > SKEWNESS_MAX, 'bias_skewness']) if skewed else math.nan:.2f}."]
    return "\n".join(lines) + "\n"


def claims_table(store: Store, run_id: str) -> str:
    """The report's claims of the run (`reports.claims.all_claims`) as a Markdown table."""
    from reports.html.claims import summary as sentence
    from reports.images import row_images
    from reports.site import normalise

    verdicts = all_claims(normalise(store.results(run_id)), lambda row: row_images(store.root, row))
    lines = ["", "## Claims", "", "| claim | verdict | in one sentence | numbers |", "|---|---|---|---|"]
    lines += [f"| {v.claim} | {v.verdict} | {sentence(v)} | {v.numbers} |" for v in verdicts]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_id")
    parser.add_argument("--store", default="results/bssrdf.sqlite")
    parser.add_argument("--groups", type=int, default=0, help="also time the first N groups together")
    parser.add_argument("--claims", action="store_true", help="also the report's claims")
    args = parser.parse_args(argv)
    store = Store(args.store)
    print(summary(store, args.run_id, args.groups), end="")
    if args.claims:
        print(claims_table(store, args.run_id), end="")


if __name__ == "__main__":
    main()
