"""pbrt-v3's disk probe: ``SeparableBSSRDF::Sample_Sp`` and ``Pdf_Sp`` (src/core/bssrdf.cpp,
mmp/pbrt-v3 a05eb56; docs/peers-sources.md §1), on the SPEC §1 integrand.

- axis from u1: N (u1 < 1/2), T (< 3/4), B, u1 rescaled; channel ``ch = (int)(u1 * 3)``, u1 rescaled;
- r from the channel's untruncated profile (here: a lobe by ``w[k, ch]``, then the
  lobe's untruncated warp); ``r > r_max(ch)`` (0.999 quantile) loses the sample;
- segment ``base = P + r (cos phi vx + sin phi vy) - l vz / 2``, ``l = 2 sqrt(r_max^2 - r^2)``;
- one hit, the ``(int)(u1 * nFound)``-th, weight nFound;
- ``pdf = sum_a pi_a |a . n| sum_ch (1/3) pdf_ch(r_a)``, pdf_ch untruncated and without
  the ``|x - P| < r_max(ch)`` cut: biased (darker) where channels differ.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from impl_numpy import density
from impl_numpy.peer_probes import AXIS_CDF, PeerProbes, choose_rescaled, disk_vectors, lobe_table, per_lobe, \
    spec_integrand
from impl_numpy.selection import select_one_by_rank
from reference.peers import PEER_AXIS_PMF, pbrt_channel_rmax

CHANNEL_CDF = np.array([1.0, 2.0, 3.0]) / 3.0
# (vz, vx, vy) = (ns, ss, ts), (ss, ts, ns), (ts, ns, ss) in pbrt's frame order (ss, ts, ns).
_ORDER = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])


@lru_cache(maxsize=16)
def channel_rmax(profile) -> np.ndarray:
    """r_max per channel (NaN for a channel without weight), remembered per profile."""
    return pbrt_channel_rmax(profile)


def channel_share(profile) -> np.ndarray:
    """g_k = (1/3) sum_ch w[k, ch] / sum_j w[j, ch]: the lobe's share of sum_ch (1/3) pdf_ch, (K,)."""
    totals = profile.weights.sum(axis=0)
    used = totals > 0
    return (profile.weights[:, used] / totals[used]).sum(axis=1) / 3.0


def sample_probes(profile, P, frames, rng) -> PeerProbes:
    n = len(P)
    u1, u2r, u2phi = rng.random((3, n))
    axis, u1 = choose_rescaled(AXIS_CDF, u1)
    channel, u1 = choose_rescaled(CHANNEL_CDF, u1)
    totals = profile.weights.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        lobe_cdf = (np.cumsum(profile.weights, axis=0) / totals).T           # (3, K) per channel
    lobe, u_r = choose_rescaled(np.nan_to_num(lobe_cdf[channel], nan=1.0), u2r)
    r = per_lobe(profile, lobe, u_r, lambda lobe_k, u: lobe_k.warp_plane(u))
    rmax = np.nan_to_num(channel_rmax(profile), nan=-1.0)[channel]
    alive = (totals[channel] > 0) & (r <= rmax)
    r = np.where(alive, r, 0.0)
    half = np.sqrt(np.maximum(rmax * rmax - r * r, 0.0))
    vz, vx, vy = disk_vectors(frames, axis, _ORDER)
    phi = 2.0 * np.pi * u2phi
    base = P + r[:, None] * (np.cos(phi)[:, None] * vx + np.sin(phi)[:, None] * vy) - half[:, None] * vz
    return PeerProbes(frames, axis, r, base, vz, 2.0 * half, alive, u_hit=u1)


def select(probes, ray, normal, n, rng):
    return select_one_by_rank(ray, n, probes.u_hit)


def weigh(profile, probes, ray, offset, normal):
    """SPEC R_c(d) (h, 3) and pbrt's Pdf_Sp (h,)."""
    d, r, cos = density.axis_geometry(np.take(probes.frames, ray, axis=0), offset, normal)
    table = lobe_table(profile, np.concatenate([d[:, None], r], axis=1))  # (h, 1 + 3, K)
    pdf = np.einsum("ha,hak,k->h", cos * PEER_AXIS_PMF, table[:, 1:], channel_share(profile))
    return spec_integrand(profile, table[:, 0], d), pdf
