"""A bumpy closed surface, curved strongly everywhere: a ball of radius R whose radius in the unit
direction x is

    rho(x) = R (1 + A sin(F x_1) sin(F x_2) sin(F x_3)),

bumps about 2 pi R / F = 0.6 mm apart, their crests' radius of curvature near 1 / (A F^2 R) =
0.1 mm, under Rm of gaussian:v=0.01 (0.353 mm). The grid sphere (`bssrdf_api.meshes.grid`) scaled
radially (rho > 0): closed, oriented outward. At a million triangles it is the bench's large mesh.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.meshes.grid import grid_size, grid_sphere

RADIUS, A, F = 1.0, 0.08, 10.0
TRIANGLES = 100_000


def rho(directions):
    """The radius of the bumpy solid along unit `directions` (..., 3), mm."""
    x = np.asarray(directions, dtype=np.float64)
    return RADIUS * (1.0 + A * np.sin(F * x[..., 0]) * np.sin(F * x[..., 1]) * np.sin(F * x[..., 2]))


def bumpy(triangles: int = TRIANGLES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3), about `triangles` faces."""
    d, _, faces = grid_sphere(*grid_size(triangles))
    return d * rho(d)[:, None], faces
