"""The fast path's multi-hit probe query answered by Mitsuba 3's `ray_intersect_preliminary`, for `bench`.

This module sits in the command-line layer, which may import both
implementations (`impl_numpy` does not import Mitsuba). `mitsuba_throughput`
runs it as a script in a subprocess (a broken libLLVM aborts the process,
which cannot be caught): ``python -m bssrdf_bench.mitsuba_rays VARIANT IN.npz THREADS``.
The script reads the mesh and the probe segments and runs the very same
multi-hit loop (`impl_numpy.multi_hit.probe_hits`: re-casts, duplicate and
parity checks) with every closest-hit query done by Mitsuba, and, interleaved
with it so that both see the same machine load, with embreex (THREADS
threads). It prints one JSON line: casts, crossings, best seconds of each,
and the time of a single query of every segment (the query without the loop).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bssrdf_api.scene import Box, Sphere
from impl_numpy.embree_scene import RayScene, build_ray_scene
from impl_numpy.multi_hit import probe_hits
from impl_numpy.tessellation import Mesh

TIMEOUT_S = 300


def mitsuba_throughput(ctx, origins, directions, lengths, threads: int = 1) -> tuple[float | None, str | None, dict]:
    """Mitsuba LLVM's Mrays/s on the same mesh and segments, or None and why not."""
    try:
        from impl_mitsuba.variant import LIBLLVM_ENV, select_variant
    except ImportError as exc:
        return None, f"impl_mitsuba.variant unavailable ({exc})", {}
    variant, reason, libllvm = select_variant(("llvm_ad_rgb",))
    if variant != "llvm_ad_rgb":
        return None, reason, {}
    env = dict(os.environ)
    if libllvm:
        env[LIBLLVM_ENV] = libllvm
    mesh, at = ctx.mesh, ctx.object.origin
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rays.npz"
        solid = mesh.solid
        shape = ({"center": solid.center - at, "radius": solid.radius} if isinstance(solid, Sphere)
                 else {"min": solid.min - at, "max": solid.max - at} if isinstance(solid, Box) else {})
        np.savez(path, vertices=mesh.vertices - at, faces=mesh.faces, normals=mesh.normals,
                 chord_error=mesh.chord_error, origins=origins - at, directions=directions,
                 lengths=lengths, offset=ctx.object.offset, **shape)
        try:
            done = subprocess.run([sys.executable, "-m", "bssrdf_bench.mitsuba_rays", variant, str(path),
                                   str(threads)], capture_output=True, text=True, env=env, timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return None, f"Mitsuba multi-hit timed out after {TIMEOUT_S} s", {}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
        return None, f"Mitsuba multi-hit failed: {last}", {}
    out = json.loads(done.stdout.strip().splitlines()[-1])
    out["query_mrays_per_s"] = out["query_rays"] / out["query_seconds"] / 1e6
    out["embreex_over_mitsuba_interleaved"] = out["seconds"] / out["embreex_seconds_interleaved"]
    return out["casts"] / out["seconds"] / 1e6, None, out


def mitsuba_figures(ctx, origins, directions, lengths, threads: int) -> dict:
    """`bench`'s Mitsuba keys: its Mrays/s and embreex over it (interleaved), or why it is unavailable."""
    mrays, why, detail = mitsuba_throughput(ctx, origins, directions, lengths, threads)
    if mrays is None:
        return {"mitsuba_mrays_per_s": None, "mitsuba_unavailable": why}
    return {"mitsuba_mrays_per_s": mrays, "probe_speedup_vs_mitsuba": detail["embreex_over_mitsuba_interleaved"],
            "mitsuba": detail}


def _scene(mi, vertices: np.ndarray, faces: np.ndarray):
    mesh = mi.Mesh("probe-mesh", len(vertices), len(faces), has_vertex_normals=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(vertices.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    params.update()
    return mi.load_dict({"type": "scene", "mesh": mesh})


def _query(mi, scene):
    """Mitsuba's closest hit in the shape of embreex's output: {"tfar", "primID"} (-1 on a miss)."""
    def query(o, d, tfar):
        ray = mi.Ray3f(mi.Point3f(o[:, 0], o[:, 1], o[:, 2]), mi.Vector3f(d[:, 0], d[:, 1], d[:, 2]))
        ray.maxt = mi.Float(np.broadcast_to(tfar, (len(o),)).astype(np.float32))
        pi = scene.ray_intersect_preliminary(ray, coherent=False)
        valid = np.array(pi.is_valid())
        return {"tfar": np.array(pi.t), "primID": np.where(valid, np.array(pi.prim_index).astype(np.int32), -1)}
    return query


def _solid(data):
    if "radius" in data:
        return Sphere(data["center"], float(data["radius"]))
    return Box(data["min"], data["max"]) if "min" in data else None


def _best_of(fn, repeats) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main(variant: str, path: str, threads: int, repeats: int = 5) -> dict:
    import mitsuba as mi

    mi.set_variant(variant)
    data = np.load(path)
    query = _query(mi, _scene(mi, data["vertices"], data["faces"]))
    mesh = Mesh(data["vertices"], data["faces"], data["normals"], float(data["chord_error"]), _solid(data))
    scene = RayScene(None, np.zeros(3), data["normals"], float(data["offset"]), mesh if mesh.solid else None,
                     query=query)
    segments = (data["origins"], data["directions"], data["lengths"])
    embree = build_ray_scene([mesh], np.zeros(3))
    ray, *_, casts = probe_hits(scene, *segments)  # compiles Mitsuba's kernels (and numba's)
    seconds = {"mitsuba": np.inf, "embreex": np.inf}
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats):
            seconds["mitsuba"] = min(seconds["mitsuba"], _best_of(lambda: probe_hits(scene, *segments), 1))
            seconds["embreex"] = min(seconds["embreex"], _best_of(lambda: probe_hits(embree, *segments, pool), 1))
    o, d, t = (np.ascontiguousarray(a, dtype=np.float32) for a in segments)
    return {"variant": variant, "casts": casts, "crossings": len(ray), "seconds": seconds["mitsuba"],
            "embreex_seconds_interleaved": seconds["embreex"], "query_rays": len(o),
            "query_seconds": _best_of(lambda: query(o, d, t), repeats)}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], sys.argv[2], int(sys.argv[3]))))
