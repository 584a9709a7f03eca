"""How the fast path's cost grows with a mesh's triangle count: the bumpy ball (bssrdf_api/meshes/bumpy.py)
at about 1e3, 1e4, 1e5 and 1e6 triangles, each size in a fresh process.

Per size: the time to make and check the mesh, the Embree BVH build (`build_ray_scenes` and Embree's commit on the first query, wall) and the
resident memory it adds, and one render (32 x 32, 16 spp, gaussian:v=0.01, mis-uniform/mis/all, one
thread, after a 1-spp warm-up): process CPU microseconds per sample and the share of it in Embree.

    python -m tools.mesh_cost [--sizes 1000 10000 100000 1000000] [--spp 16]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def measure(triangles: int, spp: int) -> dict:
    from bssrdf_api.scene import parse_scene, load_scene
    import numpy as np
    from impl_numpy.context import build_ray_scenes
    from impl_numpy.embree_scene import intersect
    from impl_numpy.render import render
    from impl_numpy.tessellation import object_triangles
    from reference.profile import parse_profile
    from reference.strategy import Strategy
    data = dict(load_scene("bumpy").canonical)
    data["object"] = dict(data["object"], triangles=triangles)
    start = time.perf_counter()
    scene = parse_scene(data).with_resolution((32, 32))
    made = time.perf_counter() - start
    mesh = object_triangles(scene.object)
    before = _rss_mb()
    start = time.perf_counter()
    kept = build_ray_scenes(scene, mesh, scene.object.center)
    one = np.zeros((1, 3), np.float32)
    intersect(kept[0], one, np.array([[0, 0, 1]], np.float32), np.ones(1, np.float32))  # Embree commits (builds) here
    build = time.perf_counter() - start
    added = _rss_mb() - before
    profile, strategy = parse_profile("gaussian:v=0.01"), Strategy.parse("mis-uniform/mis/all")
    render(scene, profile, strategy, 1, 0, threads=1)
    cpu = time.process_time()
    result = render(scene, profile, strategy, spp, 1, threads=1)
    cpu = time.process_time() - cpu
    samples = int(result.mask.sum()) * spp
    return {"triangles": len(scene.object.faces), "make_and_check_s": round(made, 3), "bvh_build_s": round(build, 3),
            "bvh_memory_mb": round(added, 1), "us_per_sample": round(1e6 * cpu / samples, 3),
            "ray_share": round(result.extra["ray_cpu_seconds"] / result.extra["job_cpu_seconds"], 3),
            "probe_rays_per_sample": round(result.probe_rays / samples, 3), "peak_rss_mb": round(
                resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000, 1000000])
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one, args.spp)))
        return
    for n in args.sizes:
        out = subprocess.run([sys.executable, "-m", "tools.mesh_cost", "--one", str(n), "--spp", str(args.spp)],
                             capture_output=True, text=True, check=True)
        print(out.stdout.strip(), flush=True)


if __name__ == "__main__":
    main()
