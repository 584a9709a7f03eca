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
