"""The ray time share of `bench` (mis-uniform/mis/all, 256 spp, 2 threads) over many renders: median and max.

    python -m tools.ray_share SCENE PROFILE [--renders 9]

`bench` reports the render of least CPU time of two, which on this VM moves by ±2 points of share
from run to run; the median of nine, alternated between two trees, compares commits
(`bash docs/measured/share-ab.sh ../old`, outputs docs/measured/share-*.txt).

The script imports only the implementation's modules, so it runs against an older tree as a file.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from bssrdf_api.scene import load_scene
from impl_numpy.bench import DEFAULT, render_figures
from impl_numpy.render import render
from reference.profile import parse_profile


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("profile")
    parser.add_argument("--renders", type=int, default=9)
    args = parser.parse_args()
    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    render(scene, profile, DEFAULT, 1, 0, threads=2)  # compiles, or loads numba's cache
    figures = []
    for _ in range(args.renders):
        start = time.process_time()
        result = render(scene, profile, DEFAULT, 256, 0, threads=2)
        figures.append(render_figures(result, time.process_time() - start))
    shares = [f["ray_time_share"] for f in figures]
    outside = statistics.median(f["outside_embree_us_per_sample"] for f in figures)
    print(json.dumps({"scene": args.scene, "profile": args.profile, "share_median": round(statistics.median(shares), 4),
                      "share_max": round(max(shares), 4), "outside_us_median": round(outside, 4)}))


if __name__ == "__main__":
    main()
