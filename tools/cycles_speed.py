"""Time per sample of real Cycles beside the fast path, the marginal cost measured in one run (docs/cycles.md).

    python -m tools.cycles_speed [--low 256] [--high 4096] [--scenes plane,slab,corner,sphere]

Each scene at 16 x 16 pixels, one thread, Color 0.8, Radius 1, Scale 0.25: Cycles' render time (the
16 `bpy.ops.render.render` calls, without Blender's start-up) and the fast path's CPU time of its tile
jobs, each at `--low` and `--high` spp; the marginal cost per sample is their difference over the
difference in samples, for Cycles and the fast path with `mis-uniform/mis/all` and `cycles-5.0`.
"""

from __future__ import annotations

import argparse

import impl_cycles.render as cycles
from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy

PROFILE = "cycles-burley:color=0.8,radius=1,scale=0.25"
STRATEGIES = ("mis-uniform/mis/all", "cycles-5.0")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--low", type=int, default=256)
    parser.add_argument("--high", type=int, default=4096)
    parser.add_argument("--scenes", default="plane,slab,corner,sphere")
    args = parser.parse_args(argv)
    profile = parse_profile(PROFILE)
    print("| scene | Cycles us/sample | " + " | ".join(f"fast path {s} us/sample" for s in STRATEGIES) + " |")
    print("|---|---|" + "---|" * len(STRATEGIES))
    for name in args.scenes.split(","):
        scene = load_scene(name).with_resolution((16, 16))
        seconds = {}
        for spp in (args.low, args.high):
            r = cycles.render(scene, profile, None, spp, 0, threads=1)
            seconds.setdefault("cycles", []).append((r.extra["render_seconds"], int(r.mask.sum()) * spp))
            for s in STRATEGIES:
                render(scene, profile, Strategy.parse(s), 2, 0, threads=1)  # meshes and compiled code warm
                f = render(scene, profile, Strategy.parse(s), spp, 0, threads=1)
                seconds.setdefault(s, []).append((f.extra["job_cpu_seconds"], int(f.mask.sum()) * spp))
        cells = []
        for key in ("cycles",) + STRATEGIES:
            (t0, n0), (t1, n1) = seconds[key]
            cells.append(f"{1e6 * (t1 - t0) / (n1 - n0):.3f}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
