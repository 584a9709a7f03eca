"""Irradiance from directional lights with shadow tests (SPEC §1).

    E_c(x) = sum_l E_l,c max(0, n(x) . w_l) V(x, w_l)
"""

from __future__ import annotations

import numpy as np

from reference.shapes import rectangle_hit
from bssrdf_api.scene import Scene


def irradiance(scene: Scene, points, normals) -> np.ndarray:
    """E_c at surface points with outward normals, shape (N, 3)."""
    x = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    total = np.zeros((len(x), 3))
    for light in scene.lights:
        cos = n @ light.direction
        lit = cos > 0
        if not np.any(lit):
            continue
        visible = _unoccluded(scene, x[lit], light.direction)
        total[lit] += np.outer(cos[lit] * visible, light.irradiance)
    return total


def _unoccluded(scene: Scene, x, direction) -> np.ndarray:
    """V(x, w) for points whose normal faces the light.

    Every object is convex, so it never shadows a point of its own that faces the
    light: only the occluders are tested (a ray test against the object itself
    would only add rounding-error self-hits, which grow with the coordinates).
    """
    d = np.broadcast_to(direction, x.shape)
    blocked = np.zeros(len(x), dtype=bool)
    for rect in scene.occluders:
        blocked |= rectangle_hit(rect, x, d) > 0
    return (~blocked).astype(np.float64)
