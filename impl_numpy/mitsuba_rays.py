"""The multi-hit probe query through Mitsuba 3's `ray_intersect_preliminary`, for the benchmark.

Run as a script in a subprocess (a broken libLLVM aborts the process, which
cannot be caught): ``python -m impl_numpy.mitsuba_rays VARIANT IN.npz THREADS``.
It reads the mesh and the probe segments written by `bench` and runs the very
same multi-hit loop (`multi_hit.probe_hits`: re-casts, duplicate and parity
checks) with every closest-hit query done by Mitsuba, and, interleaved with
it so that both see the same machine load, with embreex (THREADS threads).
It prints one JSON line: casts, crossings, best seconds of each, and the
time of a single query of every segment (the query without the loop).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from concurrent.futures import ThreadPoolExecutor

from impl_numpy.embree_scene import RayScene, build_ray_scene
from impl_numpy.multi_hit import probe_hits
from impl_numpy.tessellation import Mesh
from bssrdf_api.scene import Box, Sphere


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
    ray, _, _, casts = probe_hits(scene, *segments)  # compiles Mitsuba's kernels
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
