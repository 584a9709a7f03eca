"""Irradiance at surface points from directional lights, with shadow rays (SPEC §1).

    E_c(x) = sum_l E_l,c max(0, n(x) . w_l) V(x, w_l)

`V` comes from Embree's OCCLUDED query against the object and the occluders,
from x moved off the surface along its outward normal (the lit side); where
nothing can block a light (no occluder, a convex object: `impl_numpy.context`),
V = 1 and no ray is cast. Where only rectangle occluders can block (a convex
object), a ray whose crossing with each rectangle's plane lies
`CERTAIN_OFFSETS` ray offsets (across the ray) inside it, away from its
diagonal, or outside it, is decided by that crossing, in float64 on the float32
values Embree sees; the rays near an edge (a few in a hundred on the plane's
shadow step), near the plane or at grazing incidence go to Embree; the shadow
rays a result reports are those Embree cast. The shadow rays' origins, those
decisions and the sum are compiled loops (numba) around that query.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impl_numpy.embree_scene import CERTAIN_OFFSETS, RayScene, occluded

SHADOW_TFAR = 1e30
GRAZING = 0.1  # a light this close to a rectangle's plane (|cos|) leaves its rays to Embree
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


@njit(cache=True, nogil=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _rectangle_frames(corners):
    """Per rectangle (corners 0, 1, 3 span it; exact for any parallelogram): corner 0, its plane's unit
    normal, the dual basis g1, g2 of e1 = c1 - c0, e2 = c3 - c0 (x . g1 = a for x = a e1 + b e2) and
    the widths across the lines a = const, b = const and a = b (the diagonal 0-2): (k, 5, 3), (k, 3)."""
    k = len(corners)
    frames, widths = np.empty((k, 5, 3)), np.empty((k, 3))
    for r in range(k):
        e1, e2 = corners[r, 1] - corners[r, 0], corners[r, 3] - corners[r, 0]
        n = np.array([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]])
        area = np.sqrt(_dot(n, n))
        g11, g12, g22 = _dot(e1, e1), _dot(e1, e2), _dot(e2, e2)
        det = g11 * g22 - g12 * g12
        d = e1 + e2
        frames[r, 0], frames[r, 1] = corners[r, 0], n / area
        frames[r, 2], frames[r, 3] = (g22 * e1 - g12 * e2) / det, (g11 * e2 - g12 * e1) / det
        widths[r, 0], widths[r, 1], widths[r, 2] = area / np.sqrt(g22), area / np.sqrt(g11), area / np.sqrt(_dot(d, d))
    return frames, widths


@njit(cache=True, nogil=True)
def _rectangle_shadows(origins, direction, corners, margin):
    """`BLOCKED`, `FREE` or `UNSURE` for the rays ``origins + t direction``, t > 0, against the rectangles
    `corners` (k, 4, 3; triangles 0-1-2 and 0-2-3).

    A ray's crossing ``c0 + a e1 + b e2`` with a rectangle's plane (`_rectangle_frames`) decides it
    where it lies `margin` or more, measured across the ray (margin / |cos| in the plane), inside the
    rectangle and off its diagonal, or outside it. A ray that starts within `margin` of the plane, or
    meets it at grazing incidence (|cos| < `GRAZING`), is `UNSURE`.
    """
    frames, widths = _rectangle_frames(corners)
    w = np.empty(3)
    for j in range(3):
        w[j] = np.float64(direction[0, j])
    x = np.empty(3)
    status = np.empty(len(origins), np.int8)
    for i in range(len(origins)):
        state = FREE
        for r in range(len(corners)):
            c0, unit, g1, g2 = frames[r, 0], frames[r, 1], frames[r, 2], frames[r, 3]
            height = 0.0
            for j in range(3):
                height += (c0[j] - np.float64(origins[i, j])) * unit[j]
            cosine = _dot(w, unit)
            if abs(cosine) < GRAZING or abs(height) <= margin:
                state = UNSURE
                continue
            t = height / cosine
            if t < 0:
                continue
            for j in range(3):
                x[j] = np.float64(origins[i, j]) + t * w[j] - c0[j]
            a, b = _dot(x, g1), _dot(x, g2)
            m = margin / abs(cosine)
            if (-a if a < 0 else a - 1) * widths[r, 0] > m or (-b if b < 0 else b - 1) * widths[r, 1] > m:
                continue  # outside the strip of a or of b by more than the margin
            if (min(a, 1 - a) * widths[r, 0] > m and min(b, 1 - b) * widths[r, 1] > m
                    and abs(a - b) * widths[r, 2] > m):
                state = BLOCKED
                break
            state = UNSURE
        status[i] = state
    return status


def _blocked(scene: RayScene, origins, direction, pool=None) -> tuple[np.ndarray, int]:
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
