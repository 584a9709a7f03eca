"""Probe segments: axis, lobe, disk point and chord for a batch of samples (SPEC §3, steps 1-4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T, B completing unit normals n (..., 3): Duff et al. 2017, "Building an Orthonormal Basis, Revisited"."""
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.where(z >= 0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    t = np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    bt = np.stack([b, sign + y * y * a, -y], axis=-1)
    return t, bt


def shading_frames(N: np.ndarray) -> np.ndarray:
    """Rows N, T, B of the shading frame of every normal: shape (n, 3, 3)."""
    T, B = orthonormal_basis(N)
    return np.stack([N, T, B], axis=1)


@dataclass
class Probes:
    """A batch of sampled probe segments ``start + t * axis``, ``t in [0, length]``."""

    axis_index: np.ndarray  # (n,) 0 = N, 1 = T, 2 = B
    lobe: np.ndarray        # (n,) chosen lobe (0 for the uniform-disk baseline)
    start: np.ndarray       # (n, 3)
    axis: np.ndarray        # (n, 3) unit
    length: np.ndarray      # (n,) 2 h, h = sqrt(Rm_k^2 - r^2)


_ROLLED = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])


def _choose(pmf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF choice of an index from `pmf` (zero-probability entries are never chosen)."""
    return np.minimum(np.searchsorted(np.cumsum(pmf), u, side="right"), len(pmf) - 1)


def sample_probes(profile, strategy, P: np.ndarray, frames: np.ndarray, u: np.ndarray) -> Probes:
    """Probe segments for shading points `P` (n, 3) with `frames` (n, 3, 3) from uniforms `u` (n, 4).

    The disk of axis a is spanned by the other two frame vectors; the radius
    comes from the chosen lobe's warp (or is uniform over the disk of radius
    ``Rm_max`` for the baseline), the angle is uniform.
    """
    if strategy.peer is not None:  # a peer samples its own probes (impl_numpy/peers.py)
        raise ValueError(f"sample_probes: {strategy.peer!r} is a peer strategy, not a SPEC §3 one")
    n = len(P)
    rows = np.arange(n)
    if strategy.baseline:
        axis_index = np.zeros(n, dtype=np.int64)
        lobe = np.zeros(n, dtype=np.int64)
        rm = np.full(n, profile.rm_max)
        r = rm * np.sqrt(u[:, 2])
    else:
        axis_index = _choose(strategy.axis_pmf, u[:, 0])
        lobe = _choose(profile.lobe_pmf, u[:, 1])
        rm = profile.rm[lobe]
        r = np.empty(n)
        for k, lobe_k in enumerate(profile.lobes):
            chosen = lobe == k
            r[chosen] = lobe_k.warp(u[chosen, 2])
    phi = 2.0 * np.pi * u[:, 3]
    # Rows (a, a + 1, a + 2 mod 3) of each frame: the axis and the two disk vectors.
    axis, disk_u, disk_w = frames[rows[:, None], _ROLLED[axis_index]].transpose(1, 0, 2)
    D = P + r[:, None] * (np.cos(phi)[:, None] * disk_u + np.sin(phi)[:, None] * disk_w)
    h = np.sqrt(np.maximum(rm * rm - r * r, 0.0))
    return Probes(axis_index, lobe, D - h[:, None] * axis, axis, 2.0 * h)
