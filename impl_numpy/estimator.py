"""The batched estimator: one value per sample for a whole batch of shading points (SPEC §3, step 5).

For every kept hit x of a sample's probe segment, with selection weight w:

- lobe ``mis``:    w f_c(x) / p(x),            f_c = R_c(|x - P|) E_c(x)
- lobe ``single``: w w[k, c] R_k(d) 1[d < Rm_k] E_c(x) / p_k(x)
- ``uniform-disk``: w f_c(x) / (|N . n(x)| / (pi Rm^2))
- a peer (``pbrt-v3``, ``cycles-2.8``, ``appleseed``): its renderer's own weight (impl_numpy/peers.py)

and a sample's value is the sum over its hits. Written independently of the
reference estimator (the cross-check compares the two); only the profile's
math (warp, pdf_disk, R, lobe_pmf, rm) is shared. The hits' geometry and
the sum are compiled loops (numba); f and p come from `impl_numpy.density`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from impl_numpy import density
from impl_numpy.irradiance import irradiance
from impl_numpy.multi_hit import probe_hits
from impl_numpy.peers import peer_hits
from impl_numpy.probes import sample_probes
from impl_numpy.selection import select_hits


@dataclass
class SampleBatch:
    values: np.ndarray  # (n, 3) per-sample sums
    probe_rays: int
    shadow_rays: int
    zero_pdf_hits: int


SUB_BATCH = 8192  # samples run through the pipeline at once: their temporaries stay in cache


def sample_values(ctx, strategy, P: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> SampleBatch:
    """One estimator sample per row of `P` (n, 3) with shading `frames` (n, 3, 3).

    The uniforms of every probe are drawn first, then the rows go through the
    pipeline SUB_BATCH at a time (the hit choices of `uniform-one` and
    `reservoir-4` draw their keys per piece).
    """
    n = len(P)
    if strategy.peer is not None:
        return SampleBatch(*peer_hits(ctx, strategy.peer, P, frames, rng))
    P, frames = np.ascontiguousarray(P, dtype=np.float64), np.ascontiguousarray(frames, dtype=np.float64)
    u = rng.random((n, 4))
    pieces = [_spec_values(ctx, strategy, P[lo:lo + SUB_BATCH], frames[lo:lo + SUB_BATCH], u[lo:lo + SUB_BATCH], rng)
              for lo in range(0, max(n, 1), SUB_BATCH)]  # n = 0: one empty piece
    values = pieces[0][0] if len(pieces) == 1 else np.concatenate([p[0] for p in pieces])  # a render's batch: one
    return SampleBatch(values, *(sum(p[k] for p in pieces) for k in (1, 2, 3)))


def _spec_values(ctx, strategy, P, frames, u, rng):
    """Per-sample values (n, 3) of a SPEC §3 strategy, probe casts, shadow rays and dropped hits."""
    profile = ctx.profile
    n = len(P)
    probes = sample_probes(profile, strategy, P, frames, u)
    ray, x, _, normal, casts = probe_hits(ctx.object, probes.start, probes.axis, probes.length)
    kept, weight = select_hits(ray, n, strategy.hits, rng)
    if strategy.hits != "all":  # take: 3-5x faster than x[i] on rows
        ray, x, normal = ray[kept], np.take(x, kept, axis=0), np.take(normal, kept, axis=0)
    E, shadow_rays = irradiance(ctx.shadow, ctx.scene.lights, x, normal)
    d, r, cos = density.hit_geometry(frames, P, ray, x, normal)
    if strategy.baseline:
        f, p = profile.Rd(d), density.uniform_disk_pdf(profile.rm_max, cos[:, 0])
    elif strategy.lobe == "mis":
        f, p = density.mis_terms(profile, strategy.axis_pmf, d, r, cos)
    else:
        f, p = density.single_terms(profile, strategy.axis_pmf, probes.lobe[ray], d, r, cos)
    values, zero = _sum_hits(ray, weight, f, p, E, n)
    return values, casts, shadow_rays, zero


@njit(cache=True, nogil=True)
def _sum_hits(ray, weight, f, p, E, n):
    """Per-sample sums (n, 3) of w f_c E_c / p over the hits with p > 0, and the count of hits with
    f E > 0 but p = 0 (dropped)."""
    values = np.zeros((n, 3))
    zero = 0
    for i in range(len(ray)):
        if p[i] > 0:
            scale = weight[i] / p[i]
            for c in range(3):
                values[ray[i], c] += scale * f[i, c] * E[i, c]
        elif f[i, 0] * E[i, 0] > 0 or f[i, 1] * E[i, 1] > 0 or f[i, 2] * E[i, 2] > 0:
            zero += 1
    return values, zero

