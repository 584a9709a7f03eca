"""Irradiance at surface points from directional lights, with shadow rays (SPEC §1).

    E_c(x) = sum_l E_l,c max(0, n(x) . w_l) V(x, w_l)

`V` comes from Embree's OCCLUDED query against the object and the occluders,
from x moved off the surface along its outward normal (the lit side); where
nothing can block a light (no occluder, a convex object: `impl_numpy.context`),
V = 1 and no ray is cast. Where only rectangle occluders can block (a convex
object), a ray whose crossing with each rectangle's plane lies
`CERTAIN_OFFSETS` inside it, away from its diagonal, or outside it, is decided
by that crossing, in float64 on the float32 values Embree sees; the rays near an
edge (a few in a hundred on the plane's shadow step) go to Embree, and their
answers with them. The shadow rays' origins, those decisions and the sum are
compiled loops (numba) around that query.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impl_numpy.embree_scene import RayScene, occluded

SHADOW_TFAR = 1e30
CERTAIN_OFFSETS = 16.0  # a crossing this many ray offsets from a rectangle's edges and diagonal decides the ray
BLOCKED, FREE, UNSURE = 1, 0, -1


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
def _rectangle_shadows(origins, direction, corners, margin):
    """`BLOCKED`, `FREE` or `UNSURE` for the rays ``origins + t direction``, t > 0, against the rectangles
    `corners` (k, 4, 3; triangles 0-1-2 and 0-2-3), by each ray's crossing with each rectangle's plane."""
    w0, w1, w2 = np.float64(direction[0, 0]), np.float64(direction[0, 1]), np.float64(direction[0, 2])
    status = np.empty(len(origins), np.int8)
    for i in range(len(origins)):
        o = (np.float64(origins[i, 0]), np.float64(origins[i, 1]), np.float64(origins[i, 2]))
        state = FREE
        for k in range(len(corners)):
            c = corners[k]
            e1 = (c[1, 0] - c[0, 0], c[1, 1] - c[0, 1], c[1, 2] - c[0, 2])
            e2 = (c[3, 0] - c[0, 0], c[3, 1] - c[0, 1], c[3, 2] - c[0, 2])
            n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
            norm = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            height = ((c[0, 0] - o[0]) * n[0] + (c[0, 1] - o[1]) * n[1] + (c[0, 2] - o[2]) * n[2]) / norm
            cosine = (w0 * n[0] + w1 * n[1] + w2 * n[2]) / norm
            if abs(cosine) < 1e-6:  # along the plane: blocked only within it
                if abs(height) <= margin:
                    state = UNSURE
                continue
            t = height / cosine
            if t < -margin:
                continue
            if t <= margin:
                state = UNSURE
                continue
            x = (o[0] + t * w0 - c[0, 0], o[1] + t * w1 - c[0, 1], o[2] + t * w2 - c[0, 2])
            l1 = np.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
            l2 = np.sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2])
            u = (x[0] * e1[0] + x[1] * e1[1] + x[2] * e1[2]) / l1
            v = (x[0] * e2[0] + x[1] * e2[1] + x[2] * e2[2]) / l2
            if u < -margin or u > l1 + margin or v < -margin or v > l2 + margin:
                continue
            diagonal = abs(u * l2 - v * l1) / np.sqrt(l1 * l1 + l2 * l2)  # distance to the edge 0-2
            if margin < u < l1 - margin and margin < v < l2 - margin and diagonal > margin:
                state = BLOCKED
                break
            state = UNSURE
        status[i] = state
    return status


def _blocked(scene: RayScene, origins, direction, pool=None) -> np.ndarray:
    """Whether each shadow ray is blocked, and how many went to Embree: decided by the rectangles where
    `scene.rectangles` is set and the decision is sure, by Embree's OCCLUDED query elsewhere."""
    if scene.rectangles is None:
        return occluded(scene, origins, direction, SHADOW_TFAR, pool), len(origins)
    status = _rectangle_shadows(origins, direction, scene.rectangles, CERTAIN_OFFSETS * scene.offset)
    blocked = status == BLOCKED
    unsure = np.nonzero(status == UNSURE)[0]
    if unsure.size:
        blocked[unsure] = occluded(scene, origins[unsure], direction, SHADOW_TFAR, pool)
    return blocked, unsure.size


@njit(cache=True, nogil=True)
def _add_light(E, lit, cos, blocked, irradiance):
    for m in range(len(lit)):
        if not blocked[m]:
            for c in range(3):
                E[lit[m], c] += cos[m] * irradiance[c]


def irradiance(scene: RayScene | None, lights, points: np.ndarray, normals: np.ndarray, pool=None):
    """E_c at `points` (h, 3) with outward unit `normals` (h, 3): shape (h, 3), and the shadow rays cast
    (by Embree); `scene` holds what can block a light (None: nothing)."""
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
            blocked, embree_rays = _blocked(scene, origins, direction, pool)
            cast += embree_rays
        _add_light(E, lit, cos, blocked, light.irradiance)
    return E, cast
