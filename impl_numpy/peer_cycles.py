"""Cycles 2.8's disk probe: ``subsurface_scatter_disk`` and ``subsurface_scatter_eval``
(intern/cycles/kernel/kernel_subsurface.h, closure/bssrdf.h; docs/peers-sources.md §2),
on the SPEC §1 integrand with Cycles' own kernels.

- frame ``make_orthonormals(Ng)``; closure (our lobe) by its mean weight, the uniform
  rescaled for the radius (``shader_bssrdf_pick``); r from the lobe truncated at its Rm;
- axis from disk_v: N (< 1/2), T (< 3/4, N and T swapped), B (N and B swapped),
  disk_v rescaled for phi; ray ``P + disk_N h + disk_P``, direction ``-disk_N``, length 2h;
- at most 4 hits (reservoir), each weighted by
  ``sum_k w K_k(d) / sum_k q_k K_k(r) * pick_a |a . Ng| / sum_b (pick_b |b . Ng|)^2``
  with r the *sampled* radius: no ``|x - P| < Rm_k`` cut (darker with several lobes),
  and Burley's K radial (brighter off the plane).
"""

from __future__ import annotations

import numpy as np

from impl_numpy.peer_probes import AXIS_CDF, PeerProbes, choose_rescaled, disk_vectors, per_lobe
from impl_numpy.selection import select_hits
from reference.peers import PEER_AXIS_PMF, cycles_kernel

# (disk_N, disk_T, disk_B) after the swap of each axis choice, as rows of (N, T, B).
_ORDER = np.array([[0, 1, 2], [1, 0, 2], [2, 1, 0]])


def cycles_frames(N: np.ndarray) -> np.ndarray:
    """Rows N, T, B of ``make_orthonormals`` (util_math.h) for unit normals N (n, 3): shape (n, 3, 3).

    T = normalize((1, 1, 1) x N), or (-1, 1, 1) x N when N's components are all equal; B = N x T.
    """
    x, y, z = N[:, 0], N[:, 1], N[:, 2]
    generic = (x != y) | (x != z)
    t = np.stack([z - y, np.where(generic, x - z, x + z), np.where(generic, y - x, -y - x)], axis=1)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.stack([N, t, np.cross(N, t)], axis=1)


def closure_pmf(profile) -> np.ndarray:
    """q_k proportional to the lobe's mean weight over the channels (``sample_weight``)."""
    mean = profile.weights.mean(axis=1)
    return mean / mean.sum()


def sample_probes(profile, P, frames, rng, pmf=None) -> PeerProbes:
    """The probe segments; `pmf` the lobe choice (default Cycles 2.8's `closure_pmf`)."""
    frames = cycles_frames(frames[:, 0])
    u_closure, disk_v = rng.random((2, len(P)))
    lobe, disk_u = choose_rescaled(np.cumsum(closure_pmf(profile) if pmf is None else pmf), u_closure)
    r = per_lobe(profile, lobe, disk_u, lambda lobe_k, u: lobe_k.warp(u))
    axis, disk_v = choose_rescaled(AXIS_CDF, disk_v)
    disk_n, disk_t, disk_b = disk_vectors(frames, axis, _ORDER)
    phi = 2.0 * np.pi * disk_v
    height = np.sqrt(np.maximum(profile.rm[lobe] ** 2 - r * r, 0.0))
    disk_p = r[:, None] * (np.cos(phi)[:, None] * disk_t + np.sin(phi)[:, None] * disk_b)
    return PeerProbes(frames, axis, r, P + height[:, None] * disk_n + disk_p, -disk_n, 2.0 * height,
                      np.ones(len(P), dtype=bool))


def select(probes, ray, normal, n, rng):
    return select_hits(ray, n, "reservoir-4", rng)


def weigh(profile, probes, ray, offset, normal, pmf=None, kernel=cycles_kernel, cut=False):
    """Cycles' eval (h, 3) and the density it divides by, pdf / axis weight (h,); `pmf` and `kernel`
    (eval, pdf of one lobe) default to Cycles 2.8's; `cut` leaves out the pdf of a lobe whose Rm the
    hit lies beyond (cycles-5.0-area-cut)."""
    d = np.sqrt(np.einsum("hi,hi->h", offset, offset))
    r = probes.r[ray]
    q = closure_pmf(profile) if pmf is None else pmf
    evals = np.zeros((len(d), 3))
    pdf = np.zeros(len(d))
    for k, lobe in enumerate(profile.lobes):
        eval_k, _ = kernel(lobe, d)
        _, pdf_k = kernel(lobe, r)
        evals += eval_k[:, None] * profile.weights[k]
        pdf += q[k] * (np.where(d < lobe.rm, pdf_k, 0.0) if cut else pdf_k)
    frames = np.take(probes.frames, ray, axis=0)
    pick = PEER_AXIS_PMF * np.abs(np.einsum("hij,hj->hi", frames, normal))   # pick_a |a . Ng|
    chosen = pick[np.arange(len(d)), probes.axis_index[ray]]
    with np.errstate(divide="ignore"):
        density = pdf * np.sum(pick * pick, axis=1) / chosen  # inf where the chosen axis grazes: weight 0
    return evals, density
