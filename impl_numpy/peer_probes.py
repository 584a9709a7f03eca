"""Pieces the peer strategies share: their probe segments, discrete choices and lobe tables.

The peers reuse one uniform for several choices, as their renderers do
(pbrt-v3 ``u1``: axis, channel, hit; Cycles ``disk_v``: axis, angle): a
choice from the CDF interval [lo, hi) leaves ``(u - lo) / (hi - lo)``, again
uniform on [0, 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.lobes import GaussianLobe
from reference.peers import PEER_AXIS_PMF

AXIS_CDF = np.cumsum(PEER_AXIS_PMF)  # 1/2 N, 1/4 T, 1/4 B in all three renderers
_BELOW_ONE = np.nextafter(1.0, 0.0)


@dataclass
class PeerProbes:
    """A batch of sampled probe segments ``start + t * direction``, ``t in [0, length]``."""

    frames: np.ndarray      # (n, 3, 3) rows N, T, B of the peer's frame
    axis_index: np.ndarray  # (n,) 0 = N, 1 = T, 2 = B
    r: np.ndarray           # (n,) sampled disk radius
    start: np.ndarray       # (n, 3)
    direction: np.ndarray   # (n, 3) unit, +-axis
    length: np.ndarray      # (n,)
    alive: np.ndarray       # (n,) False: the sample was rejected before any ray (contributes 0)
    u_hit: np.ndarray | None = None  # (n,) the uniform left for choosing a hit by rank


def choose_rescaled(cdf: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index i with cdf[i-1] <= u < cdf[i] and the uniform left over, for a shared `cdf` (K,)
    or one per sample (n, K); entries of zero probability are never chosen."""
    cdf = np.broadcast_to(cdf, (len(u), cdf.shape[-1]))
    i = np.minimum(np.sum(cdf <= u[:, None], axis=1), cdf.shape[1] - 1)
    rows = np.arange(len(u))
    lo = np.where(i > 0, cdf[rows, np.maximum(i - 1, 0)], 0.0)
    hi = cdf[rows, i]
    with np.errstate(divide="ignore", invalid="ignore"):
        rest = np.where(hi > lo, (u - lo) / (hi - lo), 0.0)
    return i, np.clip(rest, 0.0, _BELOW_ONE)


def per_lobe(profile, lobe: np.ndarray, u: np.ndarray, warp) -> np.ndarray:
    """``warp(lobe_k, u)`` for the samples of every lobe k, shape (n,)."""
    r = np.zeros(len(u))
    for k, lobe_k in enumerate(profile.lobes):
        rows = np.nonzero(lobe == k)[0]
        if rows.size:
            r[rows] = warp(lobe_k, u[rows])
    return r


def disk_vectors(frames: np.ndarray, axis_index: np.ndarray, order: np.ndarray):
    """The probe axis and the two disk vectors of every sample: rows ``order[a]`` of its frame."""
    rows = np.arange(len(frames))[:, None]
    return frames[rows, order[axis_index]].transpose(1, 0, 2)


def lobe_table(profile, radii: np.ndarray) -> np.ndarray:
    """Untruncated R_k at `radii` (...,) for every lobe: shape (..., K)."""
    if all(isinstance(lobe, GaussianLobe) for lobe in profile.lobes):
        v = np.array([lobe.v for lobe in profile.lobes])
        return np.exp(radii[..., None] ** 2 * (-0.5 / v)) * (1.0 / (2.0 * np.pi * v))
    return np.stack([lobe.R(radii) for lobe in profile.lobes], axis=-1)


def spec_integrand(profile, table_d: np.ndarray, d: np.ndarray) -> np.ndarray:
    """SPEC §1 R_c(d) = sum_k w[k, c] R_k(d) 1[d < Rm_k] from the lobe table at d: shape (h, 3)."""
    return (table_d * (d[:, None] < profile.rm)) @ profile.weights
