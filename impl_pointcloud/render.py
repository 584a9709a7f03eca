"""The point cloud's entry points: one shading point, or the camera's image (docs/point-clouds.md).

The render contract's `render` and `estimate_point` with the parameters of
`impl_pointcloud.params` as keywords. The pre-pass (points, irradiance, the index) and the
evaluation are timed apart; `RenderResult.extra` reports ``point_count``, ``point_bytes``
(the point set), ``index_bytes`` (the KD-tree's or the octree's arrays), ``prepass_seconds``,
``job_cpu_seconds`` and, for ε > 0, ``nodes_accepted``. The image is deterministic given its
point set: its variance is 0, and a difference from the exact value is a bias with certainty
(SPEC §6), which is what this method has by construction (`reference.strategy.Strategy`
``point-cloud``).
"""

from __future__ import annotations

import time

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.results import PointEstimate, RenderResult
from bssrdf_api.scene import Scene
from reference.profile import Profile
from reference.render import primary_hits
from reference.strategy import POINT_CLOUD, Strategy
from reference.surface import surface_normal
from impl_pointcloud.exact_sum import exact_sum, kd_tree, tree_bytes
from impl_pointcloud.hierarchy import hierarchical_sum
from impl_pointcloud.mesh_rays import MeshRays, check_on_mesh
from impl_pointcloud.octree import build_octree
from impl_pointcloud.params import MAX_BYTES, check_params
from impl_pointcloud.points import check_memory, distribute
from impl_pointcloud.surface import surface_pieces

BLOCK = 256  # shading points per hierarchical traversal (bounds its (point, node) pairs)


def _prepass(scene: Scene, profile: Profile, strategy: Strategy, seed: int, params: dict):
    if strategy.name != POINT_CLOUD:
        raise InputError("strategy", f"implementation point-cloud renders strategy {POINT_CLOUD!r} only, "
                                     f"got {strategy.name!r}")
    p = check_params(params)
    pieces = surface_pieces(scene, profile.rm_max)
    check_memory(pieces, p.spacing, p.max_bytes)  # before anything is allocated
    rays = MeshRays(scene) if isinstance(scene.object, MeshObject) else None  # Embree: a mesh's shadows and view
    points = distribute(scene, pieces, p.spacing, seed, rays)
    index = build_octree(points) if p.epsilon > 0 and len(points) else kd_tree(points)
    return p, points, index, rays


def _evaluate(p, points, index, profile: Profile, shading: np.ndarray) -> tuple[np.ndarray, int]:
    if p.epsilon == 0:
        return exact_sum(points, index, profile, shading), 0
    out, accepted = np.zeros((len(shading), 3)), 0
    for start in range(0, len(shading), BLOCK):
        out[start:start + BLOCK], n = hierarchical_sum(points, index, profile, shading[start:start + BLOCK],
                                                       p.epsilon)
        accepted += n
    return out, accepted


def _index_bytes(index) -> int:
    return index.nbytes if hasattr(index, "levels") else tree_bytes(index)


def render(scene: Scene, profile: Profile, strategy: Strategy, spp: int, seed: int, progress: bool = False,
           threads=None, spacing=None, epsilon=0.0, max_bytes=MAX_BYTES) -> RenderResult:
    """The camera's image by the point cloud; `spp` is recorded, not used (there are no samples)."""
    start, cpu = time.perf_counter(), time.process_time()
    p, points, index, rays = _prepass(scene, profile, strategy, seed,
                                      {"spacing": spacing, "epsilon": epsilon, "max_bytes": max_bytes})
    prepass = time.perf_counter() - start
    shading, _, mask = primary_hits(scene) if rays is None else rays.primary_hits()
    values, accepted = _evaluate(p, points, index, profile, shading[mask])
    mean = np.zeros(mask.shape + (3,))
    mean[mask] = values
    extra = {"point_count": len(points), "point_bytes": points.nbytes, "index_bytes": _index_bytes(index),
             "prepass_seconds": prepass, "job_cpu_seconds": time.process_time() - cpu}
    if p.epsilon > 0:
        extra["nodes_accepted"] = accepted
    return RenderResult(mean=mean, var=np.zeros_like(mean), mask=mask, spp=spp, seconds=time.perf_counter() - start,
                        probe_rays=0, extra=extra)


def estimate_point(scene: Scene, profile: Profile, strategy: Strategy, point, spp: int, seed: int,
                   spacing=None, epsilon=0.0, max_bytes=MAX_BYTES) -> PointEstimate:
    """L_c at one point of the object's surface by the point cloud (standard error 0: deterministic)."""
    start = time.perf_counter()
    x = np.asarray(point, dtype=np.float64)
    if isinstance(scene.object, MeshObject):  # on the surface, or an InputError
        check_on_mesh(scene.object, x)
    else:
        surface_normal(scene.object, x)
    p, points, index, _ = _prepass(scene, profile, strategy, seed,
                                   {"spacing": spacing, "epsilon": epsilon, "max_bytes": max_bytes})
    value, _ = _evaluate(p, points, index, profile, x[None])
    return PointEstimate(value=value[0], stderr=np.zeros(3), samples=len(points),
                         seconds=time.perf_counter() - start, probe_rays=0)
