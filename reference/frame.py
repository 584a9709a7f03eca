"""Tangent frames at shading points."""

from __future__ import annotations

import numpy as np


def orthonormal_basis(n) -> tuple[np.ndarray, np.ndarray]:
    """Tangents T, B with (T, B, N) right-handed and orthonormal.

    Duff et al. 2017, "Building an Orthonormal Basis, Revisited", JCGT 6(1), Listing 3.
    Works on a single normal (3,) or a batch (..., 3).
    """
    n = np.asarray(n, dtype=np.float64)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.copysign(1.0, z)
    a = -1.0 / (sign + z)
    b = x * y * a
    t = np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    bt = np.stack([b, sign + y * y * a, -y], axis=-1)
    return t, bt


def cycles_basis(n) -> tuple[np.ndarray, np.ndarray]:
    """Cycles' `make_orthonormals` (intern/cycles/util/util_math.h, Blender 2.8x): the tangent is
    normalize((1, 1, 1) x N), or (-1, 1, 1) x N when N is along (1, 1, 1); B = N x T."""
    n = np.asarray(n, dtype=np.float64)
    if n[0] != n[1] or n[0] != n[2]:
        t = np.array([n[2] - n[1], n[0] - n[2], n[1] - n[0]])
    else:
        t = np.array([n[2] - n[1], n[0] + n[2], -n[1] - n[0]])
    t /= np.linalg.norm(t)
    return t, np.cross(n, t)
