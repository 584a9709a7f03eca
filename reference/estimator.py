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
Steps 2 to 5 are the pieces in `reference.probe`, which the peers
(`reference.peers`) share.
"""

from __future__ import annotations

import numpy as np

from reference.frame import orthonormal_basis
from reference.peers import peer_contributions
from reference.probe import choose_index, lobe_integrand, probe_crossings, sample_radii, select_hits
from reference.profile import Profile
from reference.strategy import Strategy
from bssrdf_api.scene import Scene

def sample_contributions(scene: Scene, profile: Profile, strategy: Strategy, p, n, spp: int,
                         rng: np.random.Generator, record: dict | None = None) -> np.ndarray:
    """The per-sample sums f/p for `spp` samples at point `p` with normal `n`, shape (spp, 3).

    With a `record` dict, keeps in ``record["min_denominator"]`` the smallest axis denominator
    ``sum_a pi_a |a.n(x)|`` over the hits with f > 0 so far (the variance evidence of issue 17).
    """
    t_axis, b_axis = orthonormal_basis(n)
    frame = np.stack([np.asarray(n, dtype=np.float64), t_axis, b_axis])  # rows: N, T, B
    u = rng.random((spp, 4))
    if strategy.baseline:
        return _uniform_disk(scene, profile, frame, p, u)
    if strategy.peer is not None:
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
    if record is not None:
        denominator = np.abs(normals @ frame.T) @ strategy.axis_pmf                      # (spp, 2)
        seen = denominator[valid & np.any(numerator > 0, axis=-1)]
        record["min_denominator"] = min(record.get("min_denominator", np.inf), seen.min(initial=np.inf))
    return select_hits(per_hit, valid, strategy.hits, rng.random(valid.shape))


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
