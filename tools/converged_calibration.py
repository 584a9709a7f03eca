"""Calibration of compare = "converged" against compare = "exact" on the analytic scenes: the same
jobs over many seeds, judged both ways; how often each flags a bias (per job: bias_p_sidak < 0.01),
and how often the two verdicts agree.

    python -m tools.converged_calibration [--seeds 24] [--spp 64] [--resolution 12]

Each seed's job is judged against the exact image and against the one cached converged render
(embree mis-uniform/mis/all at 16 x spp, its variance in the test): an unbiased strategy measures
the false-positive rates, axis `normal` on the corner (biased at its edges, SPEC §3) the power.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import parse_suite

CASES = [("corner", "mis-uniform/mis/all"), ("sphere", "mis-uniform/mis/all"), ("slab-thin", "mis-pbrt/mis/all"),
         ("corner", "normal/mis/all")]
LEVEL = 0.01


def suite(seeds: int, spp: int, resolution: int) -> dict:
    groups = [{"name": f"{scene}-{strategy}-{compare}", "scenes": [scene], "implementations": ["embree"],
               "profiles": ["gaussian:v=0.01"], "strategies": [strategy], "spp": [spp], "compare": compare}
              for scene, strategy in CASES for compare in ("exact", "converged")]
    return {"name": "converged-calibration", "seeds": list(range(seeds)), "resolution": [resolution] * 2,
            "groups": groups}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=24)
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--resolution", type=int, default=12)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        store = Store(Path(folder) / "c.sqlite")
        run = run_suite(parse_suite(suite(args.seeds, args.spp, args.resolution)), store, LocalPool(2), progress=False)
        df = store.results(run.run_id)
    assert (df["status"] == "ok").all(), df.loc[df["status"] != "ok", "error"].tolist()
    df["compare"] = df["job_key"].str.extract(r"compare=(\w+)")[0]
    df["flag"] = df["bias_p_sidak"] < LEVEL
    print(f"{args.seeds} seeds, {args.spp} spp, {args.resolution}x{args.resolution}, gaussian:v=0.01, "
          f"flag = bias_p_sidak < {LEVEL}")
    print("scene      strategy              exact flags  converged flags  agree")
    for scene, strategy in CASES:
        rows = df[(df["scene"] == scene) & (df["strategy"] == strategy)]
        e = rows[rows["compare"] == "exact"].sort_values("seed")["flag"].to_numpy()
        c = rows[rows["compare"] == "converged"].sort_values("seed")["flag"].to_numpy()
        print(f"{scene:10s} {strategy:21s} {e.sum():3d}/{len(e):<3d} {e.mean():5.2f}   {c.sum():3d}/{len(c):<3d} "
              f"{c.mean():5.2f}       {np.mean(e == c):4.2f}")


if __name__ == "__main__":
    main()
