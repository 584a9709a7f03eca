"""Process CPU seconds of ten renders of the nightly's mix (64 x 64, one thread, after a 1-spp warm-up).

    python -m tools.ab_renders LABEL [SPP] [--job K]

Same-session A/B of two commits: check the old one out in a worktree and alternate (the script
imports only the implementation's modules, so it runs against an older tree as a file),

    for i in 1 2 3; do
        (cd ../old && PYTHONPATH=$PWD ../main/.venv/bin/python ../main/tools/ab_renders.py old 1024)
        .venv/bin/python -m tools.ab_renders new 1024
    done

and compare the minimum of each job's three times (outputs: docs/measured/ab-*.txt). When the VM
drifts within the run (whole runs then differ by 30%), alternate job by job instead, in the order
old new new old old new, with ``--job K`` (one job of `JOBS`, K = 0-9).
"""

from __future__ import annotations

import argparse
import sys
import time

from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy

JOBS = [("plane", "gaussian:v=0.01", "normal/mis/all"), ("plane", "skin", "mis-pbrt/mis/all"),
        ("slab", "burley:d=0.02", "normal/single/uniform-one"), ("slab-thin", "skin", "mis-uniform/single/all"),
        ("slab-thick", "gaussian:v=0.01", "normal/mis/uniform-one"), ("corner", "cubic:R=0.3", "mis-pbrt/single/all"),
        ("sphere", "skin", "mis-pbrt/mis/reservoir-4"), ("sphere", "gaussian:v=0.01", "mis-uniform/mis/all"),
        ("plane", "cubic:R=0.3", "uniform-disk"), ("slab", "skin", "cycles-2.8")]


def timed_render(scene_name: str, profile_spec: str, strategy_name: str, spp: int):
    """Process CPU seconds of one render after a 1-spp warm-up, and its CPU seconds inside Embree."""
    scene, profile, strategy = load_scene(scene_name), parse_profile(profile_spec), Strategy.parse(strategy_name)
    render(scene, profile, strategy, 1, 0, threads=1)
    start = time.process_time()
    result = render(scene, profile, strategy, spp, 0, threads=1)
    return time.process_time() - start, result.extra["ray_cpu_seconds"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="process CPU seconds of ten renders of the nightly's mix")
    parser.add_argument("label", help="the first word of every line (old, new)")
    parser.add_argument("spp", nargs="?", type=int, default=256)
    parser.add_argument("--job", type=int, choices=range(len(JOBS)), help="only this job (index into JOBS)")
    args = parser.parse_args(argv)
    total = 0.0
    for scene_name, profile_spec, strategy_name in JOBS if args.job is None else [JOBS[args.job]]:
        seconds, ray = timed_render(scene_name, profile_spec, strategy_name, args.spp)
        total += seconds
        print(f"{args.label} {scene_name:10s} {profile_spec:16s} {strategy_name:28s} {seconds:6.2f} s  ray {ray:5.2f}",
              flush=True)
    print(f"{args.label} total {total:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
