"""A thin curved fin (an ear's rim): a leaf 4 mm long, 2.4 mm high, whose thickness grows along it
from 0.1 to 2 Rm of gaussian:v=0.01 (Rm = 0.353 mm), bent along its length and curled across it.

The grid sphere (`bssrdf_api.meshes.grid`, poles at the tips) goes through the map

    X = L/2 u,   Y = H/2 v,   Z = t(s)/2 (1 - u^16)^(1/16) w / sqrt(1 - u^2) + B u^2 + C v^2,

``(v, w, u)`` the unit direction, ``s = (u + 1)/2`` the place along the length and
``t(s) = t_0 (t_1/t_0)^((s - 0.05)/0.9)``: t_0 at 5% of the length, t_1 at 95%. Its Jacobian is
triangular with a positive diagonal, so the mesh stays closed and oriented outward; along the
centre line (v = 0) the thickness is ``t(s) (1 - u^16)^(1/16)``: t(s) to within 1.3% for
|u| < 0.9, rounding off at the tips.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.meshes.grid import grid_size, grid_sphere

RM = 0.3525  # Rm of gaussian:v=0.01, mm: sqrt(12.46 * 0.01)
LENGTH, HEIGHT = 4.0, 2.4
THICKNESS = (0.1 * RM, 2.0 * RM)  # at the thin and at the thick end
BEND, CURL = 0.6, 0.4
TRIANGLES = 100_000


def thickness(s):
    """The fin's nominal thickness t(s) at the fraction s in [0, 1] of its length (mm)."""
    return THICKNESS[0] * (THICKNESS[1] / THICKNESS[0]) ** ((np.asarray(s, dtype=np.float64) - 0.05) / 0.9)


def fin(triangles: int = TRIANGLES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of the fin, about `triangles` faces (a quarter of the grid's
    columns across the length)."""
    n_theta, n_phi = grid_size(triangles, aspect=5.0)
    d, _, faces = grid_sphere(n_theta, n_phi)
    v, w, u = d[:, 0], d[:, 1], d[:, 2]
    ring = np.sqrt(np.maximum(1.0 - u * u, 0.0))
    across = np.divide(w, ring, out=np.zeros_like(w), where=ring > 0)  # w / sqrt(1 - u^2), 0 at the tips
    t = thickness(0.5 * (u + 1.0)) * (1.0 - u**16) ** 0.0625
    points = np.stack([0.5 * LENGTH * u, 0.5 * HEIGHT * v, 0.5 * t * across + BEND * u * u + CURL * v * v], axis=1)
    return points, faces
