"""The claims table's two point-cloud rows of a run, and the sweeps behind them (docs/point-clouds.md).

    python -m tools.pointcloud_claims STORE [RUN_ID] [--verdicts]

prints, for the newest run in STORE (or RUN_ID): per (scene, v) the point cloud's relative RMS
error at each spacing (ε = 0) and how many spacings were refused for memory, then each row's
verdict and numbers as the report computes them (`reports.claims`). ``--verdicts``: instead, the
verdict of each point-cloud job compared with a reference (`metrics.verdict.job_verdict`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from metrics.verdict import job_verdict
from reports import claims, point_cloud_rows
from reports.images import row_images
from reports.site import normalise
from suites.store import Store


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("run_id", nargs="?")
    parser.add_argument("--verdicts", action="store_true", help="each point-cloud job's verdict")
    args = parser.parse_args()
    store = Store(args.store)
    run_id = args.run_id or store.runs()[0]["run_id"]
    results = normalise(store.results(run_id))
    if args.verdicts:
        print(f"# run {run_id}: each point-cloud job's verdict")
        for _, row in results.iterrows():
            if row["impl"] == "point-cloud" and row["status"] == "ok" and row.get("exact_path"):
                print(f"{row['scene']:<7} {row['profile']:<19} {job_verdict(row).text}")
        return
    images = claims.cached(lambda row: row_images(Path(args.store).parent, row))
    print(f"# run {run_id}: the point cloud's relative RMS error against the exact image, by spacing (mm)")
    for (scene, v, res), entry in sorted(point_cloud_rows.sweeps(results, images).items()):
        pts = sorted(entry["points"], key=lambda p: p["spacing"])
        print(f"{scene:<7} v={v:<7g} " + "  ".join(f"{p['spacing']:.3g}: {p['error']:.4f}" for p in pts)
              + f"  (refused for memory: {len(entry['refused'])})")
    for claim in (claims.claim_point_cloud_memory, claims.claim_point_cloud_spacing):
        v = claim(results, images)
        print(f"\n## {v.claim}: {v.verdict}\n{v.numbers}")


if __name__ == "__main__":
    main()
