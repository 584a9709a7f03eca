"""The pieces of one probe sample (SPEC §3, steps 2 to 5 of `reference.estimator`), in float64.

Choosing a lobe, drawing its radius, casting the probe segment along the chosen
axis, the per-lobe integrand at each crossing and combining the crossings by
hit mode. The talk's estimator (`reference.estimator`) and the peers
(`reference.peers`) are both built from them.
"""

from __future__ import annotations

import numpy as np

from reference.lighting import irradiance
from reference.shapes import line_crossings

# The disk of axis a is spanned by the other two axes, in this order.
_DISK_AXES = ((1, 2), (2, 0), (0, 1))


def sample_radii(lobes, lobe, u, warp=lambda lobe_k, u: lobe_k.warp(u)) -> np.ndarray:
    """A radius per sample from its chosen lobe: ``warp(lobes[lobe[i]], u[i])``, one call per lobe."""
    r = np.empty(len(u))
    for k, lobe_k in enumerate(lobes):
        chosen = lobe == k
        r[chosen] = warp(lobe_k, u[chosen])
    return r


def choose_index(pmf, u) -> np.ndarray:
    """Index i with probability pmf[i] (inversion of the discrete CDF)."""
    cdf = np.cumsum(pmf)
    return np.minimum(np.searchsorted(cdf, u * cdf[-1], side="right"), len(pmf) - 1)


def disk_offsets(r, phi) -> np.ndarray:
    """Polar disk coordinates to (x, y) on the unit-axis disk: r (cos phi, sin phi), shape (n, 2)."""
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)


def probe_crossings(scene, frame, p, axis, r, phi, half_length):
    """Crossings of the probe segments with the object: points, normals, validity (spp, 2)."""
    a = frame[axis]
    i, j = np.array(_DISK_AXES)[axis].T
    xy = disk_offsets(r, phi)
    disk_point = p + xy[:, :1] * frame[i] + xy[:, 1:] * frame[j]
    start = disk_point - half_length[:, None] * a
    t, normals = line_crossings(scene.object, start, a)
    valid = np.isfinite(t) & (t >= 0) & (t <= 2.0 * half_length[:, None])
    hits = start[:, None, :] + np.where(valid, t, 0.0)[..., None] * a[:, None, :]
    return hits, np.where(valid[..., None], normals, 0.0), valid


def lobe_integrand(scene, profile, p, hits, normals, valid) -> np.ndarray:
    """f_{k,c}(x) = w[k,c] R_k(|x-P|) 1[|x-P| < Rm_k] E_c(x) per lobe, shape (spp, 2, K, 3)."""
    d = np.linalg.norm(hits - p, axis=-1)
    e = irradiance(scene, hits.reshape(-1, 3), normals.reshape(-1, 3)).reshape(hits.shape)
    e = np.where(valid[..., None], e, 0.0)
    r_lobes = profile.lobe_values(d)                                   # (spp, 2, K)
    return r_lobes[..., None] * profile.weights * e[..., None, :]


def kept_hits(valid, mode: str, keys) -> tuple[np.ndarray, np.ndarray]:
    """The hits a hit mode keeps (spp, hits) and their weight per sample (spp,): ``all`` every valid hit,
    weight 1; ``uniform-one`` one valid hit chosen uniformly, weight their count n; ``reservoir-4``
    min(n, 4) hits chosen uniformly, weight n / min(n, 4). `keys` holds one uniform per hit."""
    n = valid.sum(axis=1)
    if mode == "all":
        return valid, np.ones(len(valid))
    keep = 1 if mode == "uniform-one" else 4
    # A uniformly random subset of size min(n, keep): the valid hits with the smallest keys.
    keys = np.where(valid, keys, np.inf)
    rank = np.argsort(np.argsort(keys, axis=1), axis=1)
    m = np.minimum(n, keep)
    with np.errstate(divide="ignore", invalid="ignore"):
        return valid & (rank < keep), np.where(m > 0, n / np.maximum(m, 1), 0.0)


def select_hits(per_hit, valid, mode: str, keys) -> np.ndarray:
    """Combine the hits of each probe segment (SPEC §3 hit modes, `kept_hits`), shape (spp, 3)."""
    if mode == "all":
        return per_hit.sum(axis=1)
    chosen, scale = kept_hits(valid, mode, keys)
    return (per_hit * chosen[..., None]).sum(axis=1) * scale[:, None]
