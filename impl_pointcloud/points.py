"""The pre-pass: the point set over the object's surface, each point with its irradiance.

Jensen and Buhler (2002), the first pass: points spread evenly over the surface, each with
position, normal, area and the irradiance E(x_i) from the scene's lights, with shadow rays
(`reference.lighting.irradiance`, SPEC §1; on a mesh object, which may shadow itself, Embree's
`impl_pointcloud.mesh_rays`). The count is known before anything is allocated
(`point_count`), so a point set beyond the memory limit is refused with the count and the
bytes it would need, and the smallest spacing that fits (`feasible_spacing`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.rng import rng_for
from bssrdf_api.scene import Scene
from reference.lighting import irradiance
from impl_pointcloud.mesh_rays import MeshRays
from impl_pointcloud.stratify import piece_count, stratify

BYTES_PER_POINT = 80  # position, normal, irradiance (3 float64 each) and area (float64)
CHUNK = 1 << 18       # points per irradiance call (bounds the shadow test's temporaries)


@dataclass(frozen=True, eq=False)
class PointSet:
    position: np.ndarray    # (n, 3)
    normal: np.ndarray      # (n, 3) outward
    area: np.ndarray        # (n,)   the surface each point stands for, A_i
    irradiance: np.ndarray  # (n, 3) E_c(x_i)

    def __len__(self) -> int:
        return len(self.area)

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.position, self.normal, self.area, self.irradiance))

    @property
    def power(self) -> np.ndarray:
        """E_c(x_i) A_i, (n, 3): what each point contributes before the profile."""
        return self.irradiance * self.area[:, None]


def point_count(pieces, spacing: float) -> int:
    return sum(piece_count(p, spacing) for p in pieces)


def feasible_spacing(pieces, max_bytes: int) -> float:
    """The smallest spacing (to 1%) whose point set fits in `max_bytes`."""
    area = sum(p.area for p in pieces)
    spacing = np.sqrt(area * BYTES_PER_POINT / max_bytes)
    while point_count(pieces, spacing) * BYTES_PER_POINT > max_bytes:
        spacing *= 1.01
    return float(spacing)


def check_memory(pieces, spacing: float, max_bytes: int) -> int:
    """The point count at `spacing`, or an `InputError` with the count and bytes when it does not fit."""
    n = point_count(pieces, spacing)
    if n * BYTES_PER_POINT > max_bytes:
        raise InputError("spacing", f"{spacing:g} mm needs {n:,} points = {n * BYTES_PER_POINT:,} bytes, over the "
                                    f"limit of {max_bytes:,} bytes (max_bytes); the smallest spacing that fits is "
                                    f"{feasible_spacing(pieces, max_bytes):.3g} mm")
    return n


def distribute(scene: Scene, pieces, spacing: float, seed: int, rays: MeshRays | None = None) -> PointSet:
    """One point per cell of every piece (`impl_pointcloud.stratify`), seeded by (seed, scene, spacing),
    with its irradiance: shadow rays through `rays` (a mesh object), else `reference.lighting`. Call
    `check_memory` first."""
    rng = rng_for(seed, scene.digest, "point-cloud", repr(float(spacing)))
    parts = [stratify(p, spacing, rng) for p in pieces]
    position = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, 3))
    normal = np.concatenate([p[1] for p in parts]) if parts else np.zeros((0, 3))
    area = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    e = np.empty((len(area), 3))
    for start in range(0, len(area), CHUNK):
        x, n = position[start:start + CHUNK], normal[start:start + CHUNK]
        e[start:start + CHUNK] = irradiance(scene, x, n) if rays is None else rays.irradiance(x, n)
    return PointSet(position, normal, area, e)
