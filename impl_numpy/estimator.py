"""The batched estimator: one value per sample for a whole batch of shading points (SPEC §3, step 5).

For every kept hit x of a sample's probe segment, with selection weight w:

- lobe ``mis``:    w f_c(x) / p(x),            f_c = R_c(|x - P|) E_c(x)
- lobe ``single``: w w[k, c] R_k(d) 1[d < Rm_k] E_c(x) / p_k(x)
- ``uniform-disk``: w f_c(x) / (|N . n(x)| / (pi Rm^2))
- a peer (``pbrt-v3``, ``cycles-2.8``, ``appleseed``): its renderer's own weight (impl_numpy/peers.py)

and a sample's value is the sum over its hits. Written independently of the
reference estimator (the cross-check compares the two); only the profile's
math (warp, pdf_disk, R, lobe_pmf, rm) is shared.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def sample_values(ctx, strategy, P: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> SampleBatch:
    """One estimator sample per row of `P` (n, 3) with shading `frames` (n, 3, 3)."""
    profile = ctx.profile
    n = len(P)
    if strategy.peer is not None:
        ray, contribution, casts, shadow_rays, zero = peer_hits(ctx, strategy.peer, P, frames, rng)
        return SampleBatch(_per_sample(ray, contribution, n), casts, shadow_rays, zero)
    probes = sample_probes(profile, strategy, P, frames, rng.random((n, 4)))
    ray, x, prim, casts = probe_hits(ctx.object, probes.start, probes.axis, probes.length)
    kept, weight = select_hits(ray, n, strategy.hits, rng)
    ray, x, normal = ray[kept], x[kept], ctx.object.normals[prim[kept]]
    E, shadow_rays = irradiance(ctx.shadow, ctx.scene.lights, x, normal)
    d, r, cos = density.axis_geometry(frames[ray], x - P[ray], normal)
    if strategy.baseline:
        f, p = profile.Rd(d), density.uniform_disk_pdf(profile.rm_max, cos[:, 0])
    elif strategy.lobe == "mis":
        f, p = density.mis_terms(profile, strategy.axis_pmf, d, r, cos)
    else:
        f, p = density.single_terms(profile, strategy.axis_pmf, probes.lobe[ray], d, r, cos)
    positive = p > 0
    contribution = np.zeros_like(f)
    contribution[positive] = (weight[positive] / p[positive])[:, None] * f[positive] * E[positive]
    zero = int(np.count_nonzero(~positive & np.any(f * E > 0, axis=1)))
    return SampleBatch(_per_sample(ray, contribution, n), casts, shadow_rays, zero)


def _per_sample(ray: np.ndarray, contribution: np.ndarray, n: int) -> np.ndarray:
    """Sum the hits' contributions (h, 3) of each of the n samples: shape (n, 3)."""
    return np.stack([np.bincount(ray, weights=contribution[:, c], minlength=n) for c in range(3)], axis=1)
