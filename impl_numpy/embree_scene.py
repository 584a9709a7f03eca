"""Embree (embreex) scenes and the two ray queries the estimator needs.

Embree works in float32. Every coordinate handed to it is taken relative to
a local `origin` (the object's centre) before rounding, so that a scene moved
far from the world origin keeps its precision; hits come back in float64.

embreex notes (4.4): ``run`` releases the GIL, so threads scale; ``tnear`` is
fixed at 0 (multi-hit re-casts from offset origins, `multi_hit.py`); the
OCCLUDED query must be called *without* ``output`` (with it the arrays are
garbage) and returns 0 where the ray is blocked, -1 where it is free.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from impl_numpy.tessellation import Mesh

# Offset of re-cast and shadow-ray origins: this many float32 ulps of the
# scene's extent around the local origin (above Embree's own hit error).
OFFSET_ULPS = 64
# A point this many offsets from a surface, an edge or a plane is surely on its side as Embree sees it
# (the convexity rule of `multi_hit`, the rectangle shadows of `irradiance`).
CERTAIN_OFFSETS = 16.0
RAY_CHUNK = 1 << 16  # rays per Embree call when a batch is spread over threads


@dataclass(eq=False)
class RayScene:
    """An Embree scene of `meshes`, with their face normals indexed by Embree's primID."""

    embree: object
    origin: np.ndarray   # (3,) float64 local origin
    normals: np.ndarray  # (F, 3) float64 outward unit normals, all meshes concatenated
    offset: float        # re-cast / shadow-ray origin offset, scene units
    closed: Mesh | None  # the one closed mesh of the scene (crossing-parity checks), if so
    ray_seconds: list = field(default_factory=lambda: [0.0])  # CPU seconds of the calling threads inside Embree
    lock: threading.Lock = field(default_factory=threading.Lock)
    # Another engine's closest-hit query, (origins32, dirs32, tfar32) -> {"tfar", "primID"}, in place of
    # Embree's (the benchmark runs the same multi-hit loop on Mitsuba this way).
    query: object = None
    # (k, 4, 3) corners of the rectangles that alone can block a shadow ray (the rest of the scene cannot),
    # about the local origin as Embree holds them, or None (impl_numpy.irradiance).
    rectangles: np.ndarray | None = None


def build_ray_scene(meshes: list[Mesh], origin: np.ndarray) -> RayScene:
    """One Embree scene holding every mesh (a single geometry, so primID indexes all faces)."""
    origin = np.asarray(origin, dtype=np.float64)
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes])
    vertices = np.concatenate([m.vertices for m in meshes]) - origin
    faces = np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]).astype(np.int32)
    normals = np.concatenate([m.normals for m in meshes])
    extent = float(np.max(np.abs(vertices))) if len(vertices) else 1.0
    scene = rtcore_scene.EmbreeScene()  # robust=True costs ~17% and does not close the vertex gaps (multi_hit.py)
    TriangleMesh(scene, np.ascontiguousarray(vertices, dtype=np.float32), np.ascontiguousarray(faces))
    offset = OFFSET_ULPS * float(np.spacing(np.float32(max(extent, 1e-30))))
    closed = meshes[0] if len(meshes) == 1 and meshes[0].solid is not None else None
    return RayScene(scene, origin, normals, offset, closed)


def to_local(scene: RayScene, points: np.ndarray) -> np.ndarray:
    """World float64 points as contiguous float32 coordinates about the local origin."""
    return np.ascontiguousarray(points - scene.origin, dtype=np.float32)


def _run(scene: RayScene, origins32, dirs32, tfar32, occluded: bool):
    start = time.thread_time()  # CPU time: blind to other processes and to waits for the GIL
    if scene.query is not None and not occluded:
        out = scene.query(origins32, dirs32, tfar32)
    elif occluded:
        out = scene.embree.run(origins32, dirs32, dists=tfar32, query="OCCLUDED")
    else:
        out = scene.embree.run(origins32, dirs32, dists=tfar32, output=1)
    with scene.lock:
        scene.ray_seconds[0] += time.thread_time() - start
    return out


def _chunked(scene, origins32, dirs32, tfar32, occluded, pool):
    """Run the rays, split over `pool` in RAY_CHUNK pieces. `dirs32` may be one row (shared),
    `tfar32` a number (shared); embreex writes into a `tfar32` array, so chunks get copies."""
    def piece(a, i, shared):
        return a if shared else a[i:i + RAY_CHUNK]
    shared_dir, shared_tfar = len(dirs32) == 1, np.isscalar(tfar32)
    if pool is None or len(origins32) <= RAY_CHUNK:
        return [_run(scene, origins32, dirs32, tfar32 if shared_tfar else tfar32.copy(), occluded)]
    jobs = [pool.submit(_run, scene, origins32[i:i + RAY_CHUNK], piece(dirs32, i, shared_dir),
                        tfar32 if shared_tfar else tfar32[i:i + RAY_CHUNK].copy(), occluded)
            for i in range(0, len(origins32), RAY_CHUNK)]
    return [j.result() for j in jobs]


def intersect(scene: RayScene, origins32, dirs32, tfar32, pool: ThreadPoolExecutor | None = None):
    """Closest hit on each ray within (0, tfar]: distance t (float32; meaningless on a miss), primID (-1: miss)."""
    parts = _chunked(scene, origins32, dirs32, tfar32, False, pool)
    if len(parts) == 1:
        return parts[0]["tfar"], parts[0]["primID"]
    return np.concatenate([p["tfar"] for p in parts]), np.concatenate([p["primID"] for p in parts])


def occluded(scene: RayScene, origins32, dirs32, tfar32, pool: ThreadPoolExecutor | None = None) -> np.ndarray:
    """True where something blocks the ray within (0, tfar]."""
    parts = _chunked(scene, origins32, dirs32, tfar32, True, pool)
    return np.concatenate(parts) >= 0
