"""The issue-30 checks on a run of docs/measured/calibration-16.toml (docs/statistics.md).

    .venv/bin/bssrdf-bench run docs/measured/calibration-16.toml --workers 1 --store S --no-report
    .venv/bin/python docs/measured/calibration-16.py RUN_ID --store S

Prints the unbiased group's calibration at 16 spp (shares of p below 0.01 and 0.05 with the binomial
99% interval of 5%, KS, run-level alarms), the jobs judged by constant pixels, and each known-bias job
with its relative bias (``bias`` over the exact image's mean), its job p-value, the run-level verdict
and ``bias_mdb_run``: a job not detected should have a relative bias below its run-level MDB.
"""

import argparse
from pathlib import Path

import numpy as np
from scipy import stats

from bssrdf_api.exr import read_exr, split_channels
from metrics.constant import constant_bound, constant_off
from reports.images import row_images
from suites.store import Store


def bound_now(store_dir, row) -> float:
    """The constant-pixel bound of the job's stored image under this code (1.0: not judged by it)."""
    im = row_images(store_dir, row)
    off = constant_off(im.mean, im.var, im.ref, im.mask, int(row["spp"]))
    return constant_bound(im.mean, im.var, im.ref, off, im.mask, int(row["spp"]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_id")
    parser.add_argument("--store", required=True)
    args = parser.parse_args()
    store = Store(args.store, create=False)
    jobs = store.results(args.run_id)
    unbiased = jobs[jobs["strategy"].isin(["mis-uniform/mis/all", "mis-pbrt/single/uniform-one", "mis-pbrt/mis/reservoir-4"])]
    root = Path(args.store).parent
    held = jobs[jobs["bias_mdb"].isna() & jobs["bias_p_sidak"].notna()]  # p-values from the bound as run
    now = {i: bound_now(root, r) for i, r in held.iterrows()}
    judged = [i for i, b in now.items() if b < 1.0]
    tested = unbiased[unbiased["bias_mdb"].notna() | unbiased.index.isin(judged)]
    p = tested["bias_p_sidak"].to_numpy()
    lo, hi = stats.binom.interval(0.99, len(p), 0.05)
    print(f"run {args.run_id}: {len(jobs)} jobs, {int((jobs['status'] != 'ok').sum())} failed")
    print(f"unbiased at 16 spp: {len(p)} of {len(unbiased)} tested; p < 0.01 {np.mean(p < 0.01):.2%}, "
          f"p < 0.05 {np.mean(p < 0.05):.2%} (binomial 99% interval of 5%: {lo / len(p):.1%}-{hi / len(p):.1%}), "
          f"KS p {stats.kstest(p, 'uniform').pvalue:.2f}, run-level alarms {int((unbiased['bias_detected'] == 1).sum())}")
    print(f"jobs with constant pixels off the exact value: {int((jobs['bias_constant'] > 0).sum())}; held back by the "
          f"variance test with a bound as run: {len(held)} (smallest {min(held['bias_p_sidak'], default=float('nan')):.2g}); "
          f"judged by constant pixels under this code (a channel without variance): {len(judged)}")
    known = jobs[~jobs.index.isin(unbiased.index)].sort_values(["strategy", "scene", "seed"])
    print("strategy | scene | seed | relative bias | job p | detected | bias_mdb | bias_mdb_run | bias below MDB_run")
    for _, r in known.iterrows():
        ref, _, mask = split_channels(read_exr(Path(args.store).parent / r["exact_path"])[0])
        rel = r["bias"] / ref[mask].mean()
        below = abs(rel) < r["bias_mdb_run"]
        print(f"{r['strategy']} | {r['scene']} | {r['seed']} | {rel:+.4f} | {r['bias_p_sidak']:.1e} | "
              f"{int(r['bias_detected'])} | {r['bias_mdb']:.4f} | {r['bias_mdb_run']:.4f} | {'yes' if below else 'no'}")


if __name__ == "__main__":
    main()
