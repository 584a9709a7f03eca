"""A creased, concave solid: a ball pleated into sharp V-shaped valleys in longitude and latitude,
so that a probe segment crosses fold after fold (nested crossings: random chords up to 8 times,
probe segments 2 Rm long up to 5, tests/test_mesh_crossings.py).

The grid sphere's directions (`bssrdf_api.meshes.grid`) are scaled radially by

    rho(theta, phi) = R (1 - A_M (1 - |cos(M theta / 2)|) - A_K sin^2(theta) (1 - |cos(K phi / 2)|)),

whose kinks (``|cos| = 0``) are the valleys' creases: at ``phi = (2j + 1) pi / K`` and
``theta = (2i + 1) pi / M``, grid lines of a grid with ``n_phi`` a multiple of 2K and
``n_theta`` of M, so every crease is a mesh edge. ``sin^2`` fades the longitude folds at the
poles; rho > 0 everywhere, so the solid is star-shaped and the mesh closed and outward.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.meshes.grid import grid_sphere

RADIUS = 1.5
K, A_K = 16, 0.35  # longitude folds and their depth (fraction of R)
M, A_M = 8, 0.2    # latitude folds
TRIANGLES = 100_000


def rho(theta, phi):
    """The radius of the creased solid in direction (theta, phi), mm."""
    return RADIUS * (1.0 - A_M * (1.0 - np.abs(np.cos(0.5 * M * theta)))
                     - A_K * np.sin(theta) ** 2 * (1.0 - np.abs(np.cos(0.5 * K * phi))))


def crease(triangles: int = TRIANGLES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3), about `triangles` faces, every crease on a grid line."""
    n_theta = max(M, int(round(np.sqrt(triangles / 4.0) / M)) * M)
    n_phi = max(2 * K, int(round(2.0 * n_theta / (2 * K))) * 2 * K)
    d, angles, faces = grid_sphere(n_theta, n_phi)
    return d * rho(angles[:, 0], angles[:, 1])[:, None], faces
