"""Irradiance at surface points from directional lights, with shadow rays (SPEC §1).

    E_c(x) = sum_l E_l,c max(0, n(x) . w_l) V(x, w_l)

`V` comes from Embree's OCCLUDED query against the object and the occluders,
from x moved off the surface along its outward normal (the lit side).
"""

from __future__ import annotations

import numpy as np

from impl_numpy.embree_scene import RayScene, occluded, to_local

SHADOW_TFAR = 1e30


def irradiance(scene: RayScene, lights, points: np.ndarray, normals: np.ndarray, pool=None):
    """E_c at `points` (h, 3) with outward unit `normals` (h, 3): shape (h, 3), and the shadow rays cast."""
    E = np.zeros((len(points), 3))
    cast = 0
    for light in lights:
        cos = normals @ light.direction
        lit = np.nonzero(cos > 0)[0]
        if lit.size == 0:
            continue
        origins = to_local(scene, points[lit] + scene.offset * normals[lit])
        direction = light.direction[None].astype(np.float32)  # one row: embreex reuses it for every ray
        blocked = occluded(scene, origins, direction, SHADOW_TFAR, pool)
        E[lit] += np.where(blocked, 0.0, cos[lit])[:, None] * light.irradiance
        cast += lit.size
    return E, cast
