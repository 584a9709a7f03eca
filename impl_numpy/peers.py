"""Peer strategies on Embree (issue 8): what pbrt-v3, Cycles 2.8 and appleseed ship, batched.

Each peer module (peer_pbrt, peer_cycles, peer_appleseed) gives

- ``sample_probes(profile, P, frames, rng) -> PeerProbes``: its probe segments;
- ``select(probes, ray, normal, n, rng) -> (kept, weight)``: its hit choice;
- ``weigh(profile, probes, ray, x - P, normal) -> (f (h, 3), p (h,))``: the value of a
  kept hit is ``weight f_c E_c / p``;
- optionally ``resample(profile, ray, x - P, f, p, weight, n, rng) -> (chosen, factor)``: a second
  choice among the kept hits before any is lit (Cycles 5.0), their weight times `factor`.

They follow the published formulas (docs/peers-sources.md) and are written
independently of reference/peers.py; only constants and pure math
(``pbrt_channel_rmax``, ``appleseed_rmax``, ``cycles_kernel``) are shared.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impl_numpy import peer_appleseed, peer_cycles, peer_cycles50, peer_pbrt
from impl_numpy.irradiance import irradiance
from impl_numpy.multi_hit import probe_hits
from bssrdf_api.scene import HalfSpace

PEER_MODULES = {"pbrt-v3": peer_pbrt, "cycles-2.8": peer_cycles, "appleseed": peer_appleseed,
                "cycles-5.0": peer_cycles50.SHIPPED, "cycles-5.0-area": peer_cycles50.AREA,
                "cycles-5.0-area-cut": peer_cycles50.AREA_CUT}


def peer_hits(ctx, peer: str, P: np.ndarray, frames: np.ndarray, rng: np.random.Generator):
    """The value of one sample per row of `P` (n, 3) for a named peer.

    Returns
    -------
    values : ndarray (n, 3)
        Each sample's sum over its kept hits of weight f_c E_c / p (0 where p = 0 or is infinite).
    probe_rays, shadow_rays, zero_pdf_hits : int
    """
    module = PEER_MODULES[peer]
    n = len(P)
    probes = module.sample_probes(ctx.profile, P, frames, rng)
    if probes.alive.all():  # Cycles rejects no sample: no copies
        ray, x, _, normal, casts = probe_hits(ctx.object, probes.start, probes.direction, probes.length)
    else:
        alive = np.nonzero(probes.alive)[0]
        ray, x, _, normal, casts = probe_hits(ctx.object, probes.start[alive], probes.direction[alive],
                                              probes.length[alive])
        ray = alive[ray]
    if isinstance(ctx.scene.object, HalfSpace):  # its mesh is a box whose top face alone is surface (pbrt's
        on = normal[:, 2] > 0.5                     # and appleseed's probes reach 1.05 Rm_max: other faces)
        ray, x, normal = ray[on], np.compress(on, x, axis=0), np.compress(on, normal, axis=0)
    kept, weight = module.select(probes, ray, normal, n, rng)
    ray, x, normal, offset = _gather(kept, ray, x, normal, np.ascontiguousarray(P, dtype=np.float64))
    f, p = module.weigh(ctx.profile, probes, ray, offset, normal)
    resample = getattr(module, "resample", None)
    if resample is not None:  # Cycles 5.0: one kept hit per sample, by its weight, and only it is lit
        chosen, factor = resample(ctx.profile, ray, offset, f, p, weight, n, rng)
        ray, p, weight = ray[chosen], p[chosen], weight[chosen] * factor
        x, normal, f = (np.take(a, chosen, axis=0) for a in (x, normal, f))  # take: faster than a[i] on rows
    E, shadow_rays = irradiance(ctx.shadow, ctx.scene.lights, x, normal)
    values, zero = _sum_hits(ray, weight, f, p, E, n)
    return values, casts, shadow_rays, zero


@njit(cache=True, nogil=True)
def _gather(kept, ray, x, normal, P):
    """The kept hits' samples, points and normals, and their offsets x - P of their samples, in one pass."""
    h = len(kept)
    ray_k, x_k, normal_k, offset = np.empty(h, np.int64), np.empty((h, 3)), np.empty((h, 3)), np.empty((h, 3))
    for i in range(h):
        j = kept[i]
        s = ray[j]
        ray_k[i] = s
        for c in range(3):
            x_k[i, c], normal_k[i, c] = x[j, c], normal[j, c]
            offset[i, c] = x[j, c] - P[s, c]
    return ray_k, x_k, normal_k, offset


@njit(cache=True, nogil=True)
def _sum_hits(ray, weight, f, p, E, n):
    """Per-sample sums (n, 3) of the hits' weight f_c E_c / p (0 where p = 0, infinite or NaN), and
    the count of hits with f E > 0 but p = 0."""
    values = np.zeros((n, 3))
    zero = 0
    for i in range(len(ray)):
        if p[i] > 0 and np.isfinite(p[i]):
            scale = weight[i] / p[i]
            for c in range(3):
                values[ray[i], c] += scale * f[i, c] * E[i, c]
        elif p[i] == 0 and (f[i, 0] * E[i, 0] > 0 or f[i, 1] * E[i, 1] > 0 or f[i, 2] * E[i, 2] > 0):
            zero += 1
    return values, zero
