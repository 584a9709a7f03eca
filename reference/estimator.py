"""Equation 1 of King et al. 2013 with axis MIS and weight MIS (SPEC §3), in float64.

One sample at a shading point P with normal N:

1. choose an axis a in {N, T, B} with probability pi_a;
2. choose a lobe k with probability q_k;
3. draw r ~ pdf_disk_k and phi uniform: the disk point D = P + r (cos phi u + sin phi w);
4. cast the probe segment D + t a, |t| <= sqrt(Rm_k^2 - r^2), and find every crossing x_j;
5. weigh each crossing by f_c(x_j) / p(x_j) (lobe mode `mis`), or by the chosen
   lobe's share (lobe mode `single`), and keep the hits the hit mode asks for.

This is the executable specification: it is written to be read, vectorised over
the samples at one point, and every other implementation is checked against it.
"""

from __future__ import annotations

import numpy as np

from reference.frame import orthonormal_basis
from reference.lighting import irradiance
from reference.profile import Profile
from reference.shapes import line_crossings
from reference.strategy import Strategy
from bssrdf_api.scene import Scene

# The disk of axis a is spanned by the other two axes, in this order.
_DISK_AXES = ((1, 2), (2, 0), (0, 1))


def sample_contributions(scene: Scene, profile: Profile, strategy: Strategy, p, n, spp: int,
                         rng: np.random.Generator) -> np.ndarray:
    """The per-sample sums f/p for `spp` samples at point `p` with normal `n`, shape (spp, 3)."""
    t_axis, b_axis = orthonormal_basis(n)
    frame = np.stack([np.asarray(n, dtype=np.float64), t_axis, b_axis])  # rows: N, T, B
    u = rng.random((spp, 4))
    if strategy.baseline:
        return _uniform_disk(scene, profile, frame, p, u)
    if strategy.peer is not None:
        from reference.peers import peer_contributions  # peers build on this module's pieces
        return peer_contributions(scene, profile, strategy.peer, p, n, spp, rng)

    axis = choose_index(strategy.axis_pmf, u[:, 0])
    lobe = choose_index(profile.lobe_pmf, u[:, 1])
    rm = profile.rm[lobe]
    r = sample_radii(profile.lobes, lobe, u[:, 2])
    hits, normals, valid = probe_crossings(scene, frame, p, axis, r, 2.0 * np.pi * u[:, 3], np.sqrt(rm**2 - r**2))

    f = lobe_integrand(scene, profile, p, hits, normals, valid)                        # (spp, 2, K, 3)
    pdf_lobes = _pdf_per_lobe(profile, strategy.axis_pmf, frame, p, hits, normals)  # (spp, 2, K)
    if strategy.lobe == "mis":
        # Weight MIS: one-sample balance heuristic over lobes and channels, f_c / p.
        numerator = f.sum(axis=2)
        density = pdf_lobes.sum(axis=2)
    else:
        rows = np.arange(spp)
        numerator = f[rows, :, lobe, :]
        density = pdf_lobes[rows, :, lobe]
    with np.errstate(divide="ignore", invalid="ignore"):
        per_hit = np.where((valid & (density > 0))[..., None], numerator / density[..., None], 0.0)
    return select_hits(per_hit, valid, strategy.hits, rng.random(valid.shape))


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


def _pdf_per_lobe(profile, axis_pmf, frame, p, hits, normals) -> np.ndarray:
    """q_k sum_a pi_a |a.n(x)| pdf_disk_k(r_a(x)) 1[|x-P| < Rm_k], shape (spp, 2, K).

    Summing over k gives the combined density p(x) of SPEC §3 (area measure).
    """
    offset = hits - p
    d = np.linalg.norm(offset, axis=-1)
    pdf = np.zeros(d.shape + (len(profile.lobes),))
    for a, pi_a in enumerate(axis_pmf):
        if pi_a == 0:
            continue
        along = offset @ frame[a]
        r_a = np.linalg.norm(offset - along[..., None] * frame[a], axis=-1)  # distance from the axis line
        cos = np.abs(normals @ frame[a])
        for k, lobe in enumerate(profile.lobes):
            pdf[..., k] += pi_a * cos * lobe.pdf_disk(r_a)
    return pdf * profile.lobe_pmf * (d[..., None] < profile.rm)


def select_hits(per_hit, valid, mode: str, keys) -> np.ndarray:
    """Combine the hits of each probe segment (SPEC §3 hit modes), shape (spp, 3).

    ``all`` sums every hit; ``uniform-one`` keeps one valid hit chosen uniformly,
    times their count n; ``reservoir-4`` keeps min(n, 4) hits chosen uniformly,
    times n / min(n, 4). `keys` holds one uniform per hit, shape (spp, hits).
    """
    n = valid.sum(axis=1)
    if mode == "all":
        return per_hit.sum(axis=1)
    keep = 1 if mode == "uniform-one" else 4
    # A uniformly random subset of size min(n, keep): the valid hits with the smallest keys.
    keys = np.where(valid, keys, np.inf)
    rank = np.argsort(np.argsort(keys, axis=1), axis=1)
    chosen = valid & (rank < keep)
    m = np.minimum(n, keep)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(m > 0, n / np.maximum(m, 1), 0.0)
    return (per_hit * chosen[..., None]).sum(axis=1) * scale[:, None]


def _uniform_disk(scene, profile, frame, p, u) -> np.ndarray:
    """The baseline: D uniform on the disk of radius max_k Rm_k, probes along N only (u[:, :2] unused)."""
    rm = profile.rm_max
    spp = len(u)
    r = rm * np.sqrt(u[:, 2])
    hits, normals, valid = probe_crossings(scene, frame, p, np.zeros(spp, dtype=int), r, 2.0 * np.pi * u[:, 3],
                                  np.sqrt(rm**2 - r**2))
    f = lobe_integrand(scene, profile, p, hits, normals, valid).sum(axis=2)
    density = np.abs(normals @ frame[0]) / (np.pi * rm**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_hit = np.where((valid & (density > 0))[..., None], f / density[..., None], 0.0)
    return per_hit.sum(axis=1)
