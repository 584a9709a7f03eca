"""A pleated block: a slab whose top is folded into V-shaped pleats of exactly 90 degrees, walls at
45 degrees to the slab, so that each wall is perpendicular to the next (the cube's edges, concave
and convex in turn, over a whole surface).

Axis `normal` cannot reach a face perpendicular to the shading normal (SPEC §3): at every fold a
probe along N runs parallel to the next wall and never crosses it, the contribution of the wall
within Rm is lost, and the strategy is biased there; a probe along a tangent crosses fold after
fold. The block is the prism over the profile in (x, z) - top ``z = ZIGZAG(x)``, bottom ``z = -H``,
between ``x = -L`` and ``L`` - extruded over ``y in [-W, W]``: its vertices are that profile's at
both ends, every face a strip of two triangles, closed and outward by construction.
"""

from __future__ import annotations

import numpy as np

TOOTH = 0.6       # width of one pleat (mm): its depth is TOOTH / 2 (45-degree walls)
TEETH = 8
DEPTH = 1.0       # slab below the pleats' valleys (mm)
HALF_WIDTH = 1.6  # half the extrusion along y (mm)


def pleat(triangles: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of the pleated block (its size is fixed: `triangles` is not
    used, a flat wall needs two triangles)."""
    x = (np.arange(2 * TEETH + 1) - TEETH) * (TOOTH / 2)
    top = np.where(np.arange(len(x)) % 2 == 0, 0.0, TOOTH / 2)  # valleys at z = 0, ridges at TOOTH / 2
    n = len(x)
    ring = []  # per end (y = -W, +W): top profile 0..n-1, then bottom n..2n-1
    for y in (-HALF_WIDTH, HALF_WIDTH):
        ring.append(np.concatenate([np.stack([x, np.full(n, y), top], 1), np.stack([x, np.full(n, y), np.full(n, -DEPTH)], 1)]))
    v = np.concatenate(ring)
    t0, b0, t1, b1 = np.arange(n), n + np.arange(n), 2 * n + np.arange(n), 3 * n + np.arange(n)
    i = np.arange(n - 1)
    faces = [
        np.stack([t0[i], t1[i], t1[i + 1]], 1), np.stack([t0[i], t1[i + 1], t0[i + 1]], 1),  # pleated top
        np.stack([b0[i], b0[i + 1], b1[i + 1]], 1), np.stack([b0[i], b1[i + 1], b1[i]], 1),  # bottom
        np.stack([t0[i], t0[i + 1], b0[i + 1]], 1), np.stack([t0[i], b0[i + 1], b0[i]], 1),  # end y = -W
        np.stack([t1[i], b1[i + 1], t1[i + 1]], 1), np.stack([t1[i], b1[i], b1[i + 1]], 1),  # end y = +W
        np.array([[t0[0], b0[0], b1[0]], [t0[0], b1[0], t1[0]]]),                             # side x = -L
        np.array([[t0[-1], t1[-1], b1[-1]], [t0[-1], b1[-1], b0[-1]]]),                       # side x = +L
    ]
    return v, np.concatenate(faces)[:, ::-1]  # the strips above wind clockwise seen from outside
