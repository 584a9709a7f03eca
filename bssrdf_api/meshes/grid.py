"""A closed latitude-longitude grid: the base surface every built-in mesh deforms.

`n_theta` rows of latitude between the poles (each pole one vertex, joined to its first ring by
a fan), `n_phi` columns of longitude. Every edge is shared by exactly two triangles, all wound
counter-clockwise seen from outside, so any map ``x -> rho(x) x`` with ``rho > 0`` (a star-shaped
solid) or any orientation-preserving map of space keeps the mesh closed and oriented outward.
Grid lines lie at ``theta_i = i pi / n_theta`` and ``phi_j = 2 pi j / n_phi``: a crease put on
one of them is a mesh edge (`bssrdf_api.meshes.crease`).
"""

from __future__ import annotations

import numpy as np


def grid_sphere(n_theta: int, n_phi: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors, their (theta, phi), and faces of the grid: ``2 n_phi (n_theta - 1)`` triangles.

    Returns
    -------
    directions : (V, 3) float64
        ``(sin t cos p, sin t sin p, cos t)``; vertex 0 the north pole, V - 1 the south pole.
    angles : (V, 2) float64
        ``(theta, phi)`` of every vertex (phi 0 at the poles).
    faces : (F, 3) int64
    """
    if n_theta < 2 or n_phi < 3:
        raise ValueError(f"grid_sphere needs n_theta >= 2 and n_phi >= 3, got {n_theta}, {n_phi}")
    theta = np.arange(1, n_theta) * (np.pi / n_theta)
    phi = np.arange(n_phi) * (2.0 * np.pi / n_phi)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    angles = np.concatenate([[[0.0, 0.0]], np.stack([t.ravel(), p.ravel()], axis=1), [[np.pi, 0.0]]])
    st = np.sin(angles[:, 0])
    directions = np.stack([st * np.cos(angles[:, 1]), st * np.sin(angles[:, 1]), np.cos(angles[:, 0])], axis=1)
    directions[0], directions[-1] = (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)
    south = len(angles) - 1
    ring = 1 + np.arange(n_theta - 1)[:, None] * n_phi + np.arange(n_phi)[None, :]  # (rows, n_phi)
    nxt = np.roll(ring, -1, axis=1)
    north_fan = np.stack([np.zeros(n_phi, np.int64), ring[0], nxt[0]], axis=1)
    south_fan = np.stack([np.full(n_phi, south), nxt[-1], ring[-1]], axis=1)
    a, b, c, d = ring[:-1], nxt[:-1], ring[1:], nxt[1:]  # a-b on the upper row, c-d below
    quads = np.concatenate([np.stack([a, c, d], -1).reshape(-1, 3), np.stack([a, d, b], -1).reshape(-1, 3)])
    return directions, angles, np.concatenate([north_fan, quads, south_fan]).astype(np.int64)


def grid_size(triangles: int, aspect: float = 2.0) -> tuple[int, int]:
    """``(n_theta, n_phi)`` with ``n_phi = aspect n_theta`` whose grid has about `triangles` faces."""
    n_theta = max(2, int(round(np.sqrt(triangles / (2.0 * aspect)))))
    return n_theta, max(3, int(round(aspect * n_theta)))
