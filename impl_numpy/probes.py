"""Probe segments: axis, lobe, disk point and chord for a batch of samples (SPEC §3, steps 1-4).

The choices, the Gaussian warps and the segments are compiled loops (numba);
a lobe without a closed-form warp (cubic, Burley) is inverted per sample by
`impl_numpy.warps` on the samples that chose it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from impl_numpy.warps import warp
from reference.lobes import GaussianLobe
from reference.strategy import AXIS_PMFS

_GAUSSIAN, _OTHER = 0, 1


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


@njit(cache=True, nogil=True)
def _choose(cdf, u):
    """Inverse-CDF choice: the number of entries of `cdf` <= u, at most len - 1 (zero-probability
    entries are never chosen)."""
    i = 0
    while i < len(cdf) - 1 and cdf[i] <= u:
        i += 1
    return i


@njit(cache=True, nogil=True)
def _choices(u, axis_cdf, lobe_cdf, expm1_rm):
    """Axis and lobe of every sample, and ``xi (1 - exp(-Rm_k^2 / 2 v_k))``, the argument of
    log1p in the Gaussian warp (numpy's log1p is vectorised, math.log1p is not)."""
    n = len(u)
    axis_index, lobe, arg = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n)
    for i in range(n):
        axis_index[i], lobe[i] = _choose(axis_cdf, u[i, 0]), _choose(lobe_cdf, u[i, 1])
        arg[i] = u[i, 2] * expm1_rm[lobe[i]]
    return axis_index, lobe, arg


@njit(cache=True, nogil=True)
def _radii(lobe, log_term, kind, v, below_rm, rm):
    """Radius r (Gaussian lobes: r = sqrt(-2 v log(1 - xi (1 - exp(-Rm^2 / 2v)))) below Rm, SPEC §2;
    others: NaN, filled in by the caller) and half chord h = sqrt(Rm_k^2 - r^2) of every sample."""
    n = len(lobe)
    r, h = np.empty(n), np.empty(n)
    for i in range(n):
        k = lobe[i]
        if kind[k] == _GAUSSIAN:
            r[i] = min(math.sqrt(-2.0 * v[k] * log_term[i]), below_rm[k])
            h[i] = math.sqrt(max(rm[k] * rm[k] - r[i] * r[i], 0.0))
        else:
            r[i] = h[i] = np.nan
    return r, h


@njit(cache=True, nogil=True)
def _segments(P, frames, u, axis_index, r, h):
    """Start ``D - h a`` and axis ``a`` of every segment, D the disk point at radius r, angle 2 pi u3, on
    the disk spanned by frame rows a + 1, a + 2 (mod 3)."""
    n = len(P)
    start, axis = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        a = axis_index[i]
        b, c = (a + 1) % 3, (a + 2) % 3
        phi = 2.0 * math.pi * u[i, 3]
        cu, su = r[i] * math.cos(phi), r[i] * math.sin(phi)
        for j in range(3):
            axis[i, j] = frames[i, a, j]
            start[i, j] = P[i, j] + (cu * frames[i, b, j] + su * frames[i, c, j]) - h[i] * frames[i, a, j]
    return start, axis


@lru_cache(maxsize=None)
def _axis_cdf(axis: str) -> np.ndarray:
    """The CDF of a named axis pmf (`reference.strategy.AXIS_PMFS`), read-only."""
    cdf = np.cumsum(AXIS_PMFS[axis])
    cdf.flags.writeable = False
    return cdf


@lru_cache(maxsize=16)
def _lobe_table(profile):
    """Per lobe: kind, v (Gaussians), exp(-Rm^2 / 2v) - 1, the largest radius below Rm, Rm; and the
    lobe CDF (profiles hash by identity: computed once per profile)."""
    gauss = [isinstance(lobe, GaussianLobe) for lobe in profile.lobes]
    v = np.array([lobe.v if g else 1.0 for lobe, g in zip(profile.lobes, gauss)])
    rm = profile.rm
    return (np.array([_GAUSSIAN if g else _OTHER for g in gauss]), v, np.expm1(-rm * rm / (2.0 * v)),
            np.nextafter(rm, 0.0), rm, np.cumsum(profile.lobe_pmf))


def sample_probes(profile, strategy, P: np.ndarray, frames: np.ndarray, u: np.ndarray) -> Probes:
    """Probe segments for shading points `P` (n, 3) with `frames` (n, 3, 3) from uniforms `u` (n, 4).

    The disk of axis a is spanned by the other two frame vectors; the radius
    comes from the chosen lobe's warp (or is uniform over the disk of radius
    ``Rm_max`` for the baseline), the angle is uniform.
    """
    if strategy.peer is not None:  # a peer samples its own probes (impl_numpy/peers.py)
        raise ValueError(f"sample_probes: {strategy.peer!r} is a peer strategy, not a SPEC §3 one")
    P, frames, u = (np.ascontiguousarray(a, dtype=np.float64) for a in (P, frames, u))
    n = len(P)
    if strategy.baseline:
        axis_index, lobe = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        r = profile.rm_max * np.sqrt(u[:, 2])
        h = np.sqrt(np.maximum(profile.rm_max ** 2 - r * r, 0.0))
    else:
        kind, v, expm1_rm, below_rm, rm, lobe_cdf = _lobe_table(profile)
        axis_index, lobe, arg = _choices(u, _axis_cdf(strategy.axis), lobe_cdf, expm1_rm)
        r, h = _radii(lobe, np.log1p(arg, out=arg), kind, v, below_rm, rm)
        for k, lobe_k in enumerate(profile.lobes):
            if not isinstance(lobe_k, GaussianLobe):
                chosen = np.nonzero(lobe == k)[0]
                r[chosen] = warp(lobe_k, u[chosen, 2])
                h[chosen] = np.sqrt(np.maximum(lobe_k.rm ** 2 - r[chosen] ** 2, 0.0))
    start, axis = _segments(P, frames, u, axis_index, r, h)
    return Probes(axis_index, lobe, start, axis, 2.0 * h)
