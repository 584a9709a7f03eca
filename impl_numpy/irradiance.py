"""Irradiance at surface points from directional lights, with shadow rays (SPEC §1).

    E_c(x) = sum_l E_l,c max(0, n(x) . w_l) V(x, w_l)

`V` comes from Embree's OCCLUDED query against the object and the occluders,
from x moved off the surface along its outward normal (the lit side); where
nothing can block a light (no occluder, a convex object: `impl_numpy.context`),
V = 1 and no ray is cast. The shadow rays' origins and the sum are
compiled loops (numba) around that query.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impl_numpy.embree_scene import RayScene, occluded

SHADOW_TFAR = 1e30


@njit(cache=True, nogil=True)
def _shadow_rays(points, normals, direction, offset, local):
    """The lit points (n . w > 0), their cosines, and their shadow-ray origins: float32, about `local`."""
    h = len(points)
    lit, cos = np.empty(h, np.int64), np.empty(h)
    origins = np.empty((h, 3), np.float32)
    m = 0
    for i in range(h):
        c = normals[i, 0] * direction[0] + normals[i, 1] * direction[1] + normals[i, 2] * direction[2]
        if c > 0:
            lit[m], cos[m] = i, c
            for j in range(3):
                origins[m, j] = (points[i, j] + offset * normals[i, j]) - local[j]
            m += 1
    return lit[:m], cos[:m], origins[:m]


@njit(cache=True, nogil=True)
def _add_light(E, lit, cos, blocked, irradiance):
    for m in range(len(lit)):
        if not blocked[m]:
            for c in range(3):
                E[lit[m], c] += cos[m] * irradiance[c]


def irradiance(scene: RayScene | None, lights, points: np.ndarray, normals: np.ndarray, pool=None):
    """E_c at `points` (h, 3) with outward unit `normals` (h, 3): shape (h, 3), and the shadow rays cast;
    `scene` holds what can block a light (None: nothing)."""
    points, normals = np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64)
    E = np.zeros((len(points), 3))
    cast = 0
    offset, local = (0.0, np.zeros(3)) if scene is None else (scene.offset, scene.origin)
    for light in lights:
        lit, cos, origins = _shadow_rays(points, normals, light.direction, offset, local)
        if lit.size == 0:
            continue
        if scene is None:
            blocked = np.zeros(lit.size, dtype=np.bool_)
        else:
            direction = light.direction[None].astype(np.float32)  # one row: embreex reuses it for every ray
            blocked = occluded(scene, origins, direction, SHADOW_TFAR, pool)
            cast += lit.size
        _add_light(E, lit, cos, blocked, light.irradiance)
    return E, cast
