"""The report's "Blender Cycles" section as a Markdown table, for the docs (docs/cycles.md).

    .venv/bin/python -m tools.cycles_report RUN_ID [--store results/bssrdf.sqlite]

One row per Cycles job of the run (`reports.html.cycles.cycles_rows`): Cycles and each model over the
exact value, Cycles' verdict, the test of Cycles against `cycles-5.0` and the cause. The output is
committed under ``docs/measured/``.
"""

from __future__ import annotations

import argparse

from reports.html.cycles import CYCLES, SHOWN, cycles_rows
from reports.html.format import fmt
from reports.site import report_context
from suites.store import Store


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_id")
    parser.add_argument("--store", default="results/bssrdf.sqlite")
    args = parser.parse_args(argv)
    store = Store(args.store)
    run_id = store.runs("cycles")[0]["run_id"] if args.run_id == "latest" else args.run_id
    ctx = report_context(store, run_id, None, None, [], 0.01)
    print(f"run {run_id}\n")
    print("| scene | profile | seeds | Cycles / exact | verdict | " + " | ".join(f"{s} / exact" for s in SHOWN)
          + " | Cycles vs cycles-5.0 | cause |")
    print("|---" * (7 + len(SHOWN)) + "|")
    for r in cycles_rows(ctx):
        ratios = [r["ratios"][s].text() if r["ratios"].get(s) else "—" for s in (CYCLES,) + SHOWN]
        agree = "not tested" if r["agree"] is None else (
            f"{'agree' if r['agree'] else 'differ'} (p {fmt(r['model_p'], 2)}, Holm {fmt(r['model_p_holm'], 2)}, "
            f"MDB {100 * r['model_mdb']:.2f}%)")
        profile = r["profile"].removeprefix("cycles-burley:")
        print(f"| {r['scene']} | {profile} | {r['seeds']} | {ratios[0]} | {r['verdicts'][CYCLES]['text']} | "
              + " | ".join(ratios[1:]) + f" | {agree} | {r['cause']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
