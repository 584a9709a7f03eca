"""appleseed's disk probe: ``SeparableBSSRDF::do_sample`` with the Gaussian BSSRDF
(separablebssrdf.cpp bac706e, gaussianbssrdf.cpp 95ef2b7; docs/peers-sources.md §3),
on the SPEC §1 integrand. Gaussian lobes only.

- one Rmax for every lobe, ``Rmax^2 = 13.8155 v_max``; lobe by q_k (appleseed: by reflectance);
- ``r = sample_disk_gaussian(u umax, k)``: ``sqrt(-log(1 - u umax) / k)``, ``k = 1 / 2v``,
  ``umax = 1 - exp(-k Rmax^2)``; axis N (< 1/2), U (< 3/4), V;
- probe from ``P + disk + h a`` along ``-a``, ``h = sqrt(Rmax^2 - r^2)``; candidates are the
  hits with ``|a . n| > 1e-6``, the first 16 along the ray; one chosen uniformly, weight
  their count;
- ``P_b = pi_b |b . n| sum_k q_k G_k(r_b) / 0.999`` and weight ``P_a / sum_b P_b^2``
  (power heuristic over axes): the 1/0.999 on narrow lobes darkens by <= 0.1%.
"""

from __future__ import annotations

import numpy as np

from impl_numpy import density
from impl_numpy.peer_probes import AXIS_CDF, PeerProbes, choose_rescaled, disk_vectors, lobe_table, per_lobe, \
    spec_integrand
from impl_numpy.selection import select_one_by_rank
from reference.peers import PEER_AXIS_PMF, appleseed_rmax

MAX_CANDIDATES = 16   # separablebssrdf.cpp MaxCandidateCount
MIN_DOT_NN = 1e-6     # candidates need |a . n| above this
PDF_MASS = 0.999      # evaluate_profile_pdf divides every lobe by the mass below Rmax of the widest
_ORDER = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])


def sample_probes(profile, P, frames, rng) -> PeerProbes:
    rmax = appleseed_rmax(profile)  # raises InputError for non-Gaussian lobes
    s_lobe, u_r, u_phi, u_axis, s_hit = rng.random((5, len(P)))
    lobe, _ = choose_rescaled(np.cumsum(profile.lobe_pmf), s_lobe)

    def sample_disk_gaussian(lobe_k, u):
        k = 0.5 / lobe_k.v
        umax = -np.expm1(-k * rmax * rmax)
        return np.sqrt(-np.log1p(-u * umax) / k)

    r = per_lobe(profile, lobe, u_r, sample_disk_gaussian)
    alive = (r > 0) & (r < rmax)  # do_sample returns false on radius 0 or beyond the max
    axis, _ = choose_rescaled(AXIS_CDF, u_axis)
    a, disk_u, disk_w = disk_vectors(frames, axis, _ORDER)
    phi = 2.0 * np.pi * u_phi
    h = np.sqrt(np.maximum(rmax * rmax - r * r, 0.0))
    entry = P + r[:, None] * (np.cos(phi)[:, None] * disk_u + np.sin(phi)[:, None] * disk_w) + h[:, None] * a
    return PeerProbes(frames, axis, r, entry, -a, 2.0 * h, alive, u_hit=s_hit)


def select(probes, ray, normal, n, rng):
    a = probes.frames[ray, probes.axis_index[ray]]
    candidate = np.nonzero(np.abs(np.einsum("hi,hi->h", a, normal)) > MIN_DOT_NN)[0]
    kept, weight = select_one_by_rank(ray[candidate], n, probes.u_hit, first=MAX_CANDIDATES)
    return candidate[kept], weight


def weigh(profile, probes, ray, offset, normal):
    """SPEC R_c(d) (h, 3) and appleseed's density over its MIS weight, sum_b P_b^2 / P_a (h,)."""
    rmax = appleseed_rmax(profile)
    q = profile.lobe_pmf
    d, r, cos = density.axis_geometry(np.take(probes.frames, ray, axis=0), offset, normal)
    rows = np.arange(len(d))
    axis = probes.axis_index[ray]
    r[rows, axis] = probes.r[ray]  # the chosen axis's pdf is evaluated at the sampled radius
    table = lobe_table(profile, np.concatenate([d[:, None], r], axis=1))   # (h, 1 + 3, K)
    disk_pdf = np.where(r <= rmax, table[:, 1:] @ q / PDF_MASS, 0.0)
    strategy_pdf = PEER_AXIS_PMF * cos * disk_pdf                         # P_b, (h, 3)
    chosen = strategy_pdf[rows, axis]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(chosen > 0, np.sum(strategy_pdf**2, axis=1) / chosen, np.inf)
    return spec_integrand(profile, table[:, 0], d), p
