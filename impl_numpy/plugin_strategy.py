"""Strategy plug-ins on the fast path: the group ``bssrdf_bench.strategies`` (docs/plugins.md).

A strategy hook is any object (a module, an instance) with

- ``sample_probes(profile, strategy, P, frames, rng) -> probes``: one probe segment per row of
  the shading points ``P`` (n, 3) with frames ``frames`` (n, 3, 3) (rows N, T, B); ``probes``
  is any object with ``start`` (n, 3), unit ``direction`` (n, 3) and ``length`` (n,), handed
  back to ``weigh`` unchanged (keep whatever else you need on it);
- ``weigh(profile, strategy, probes, ray, offset, normal) -> (f, p)``: for every kept hit,
  the segment ``ray`` (h,) it lies on, ``offset = x - P`` (h, 3) and the outward ``normal``
  (h, 3): the integrand's profile part ``f`` (h, 3) and the density ``p`` (h,) it divides by;
- optionally ``select(strategy, ray, n, rng) -> (kept, weight)``: which hits count, and
  their weights (default: every hit, weight 1).

The host (this module) gives the rest, the same code as the built-in ``embree``:
the Embree meshes (`impl_numpy.context`), every crossing of each segment
(`impl_numpy.multi_hit.probe_hits`), the irradiance with shadow rays
(`impl_numpy.irradiance`), shading points and frames, random streams per tile
and the per-pixel moments, batch means and tail the verdicts read. A sample's
value is ``sum over kept hits of weight f_c E_c / p`` (hits with ``p <= 0`` are dropped and counted in a warning).
`strategy` is the job's named strategy (``AXIS/LOBE/HITS``): a hook may read
its ``axis_pmf``, ``lobe`` and ``hits`` or ignore them.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from bssrdf_api.batches import BATCHES
from bssrdf_api.results import PointEstimate, RenderResult
from bssrdf_api.rng import rng_for
from bssrdf_api.tail import PER_PIXEL, tail_fields
from impl_numpy.context import cached_context
from impl_numpy.irradiance import irradiance
from impl_numpy.moments import PixelMoments
from impl_numpy.multi_hit import probe_hits
from impl_numpy.primary import shading_points
from impl_numpy.probes import shading_frames
from impl_numpy.render import TILE
from reference.surface import surface_normal

HOOK_METHODS = ("sample_probes", "weigh")
BATCH = 1 << 13  # samples per call of the hook (bounds its temporaries)


@dataclass
class Batch:
    values: np.ndarray  # (n, 3) per-sample sums
    probe_rays: int
    zero_pdf_hits: int


def _all_hits(strategy, ray, n, rng):
    return np.arange(ray.size), np.ones(ray.size)


def hook_values(ctx, hook, strategy, P: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> Batch:
    """One sample of the hook's estimator per row of `P` (n, 3)."""
    n = len(P)
    probes = hook.sample_probes(ctx.profile, strategy, P, frames, rng)
    start, direction, length = (np.asarray(getattr(probes, a), dtype=np.float64)
                                for a in ("start", "direction", "length"))
    if start.shape != (n, 3) or direction.shape != (n, 3) or length.shape != (n,):
        raise ValueError(f"sample_probes returned start {start.shape}, direction {direction.shape}, "
                         f"length {length.shape} for {n} samples; expected ({n}, 3), ({n}, 3), ({n},)")
    ray, x, _, normal, casts = probe_hits(ctx.object, start, direction, length)
    kept, weight = getattr(hook, "select", _all_hits)(strategy, ray, n, rng)
    ray, x, normal = ray[kept], x[kept], normal[kept]
    E, _ = irradiance(ctx.shadow, ctx.scene.lights, x, normal)
    f, p = (np.asarray(a, dtype=np.float64) for a in hook.weigh(ctx.profile, strategy, probes, ray, x - P[ray],
                                                                  normal))
    if f.shape != (len(ray), 3) or p.shape != (len(ray),):
        raise ValueError(f"weigh returned f {f.shape} and p {p.shape} for {len(ray)} hits; "
                         f"expected ({len(ray)}, 3) and ({len(ray)},)")
    usable = p > 0
    contribution = np.zeros_like(f)
    contribution[usable] = (weight[usable] / p[usable])[:, None] * f[usable] * E[usable]
    zero = int(np.count_nonzero(~usable & np.any(f * E > 0, axis=1)))
    values = np.stack([np.bincount(ray, weights=contribution[:, c], minlength=n) for c in range(3)], axis=1)
    return Batch(values, casts, zero)


class StrategyImplementation:
    """A strategy hook as an implementation: ``render`` and ``estimate_point`` of the render contract."""

    def __init__(self, name: str, hook):
        missing = [m for m in HOOK_METHODS if not callable(getattr(hook, m, None))]
        if missing:
            raise TypeError(f"strategy {name!r} lacks {', '.join(missing)} (docs/plugins.md)")
        self.name, self.hook = name, hook

    def _moments(self, ctx, strategy, P, N, pixel, spp, rng, stats) -> PixelMoments:
        """`spp` samples at every point of P (m, 3), pixels `pixel` (row-major), in order."""
        frames = shading_frames(N)
        moments = PixelMoments(pixel, spp)
        per_batch = max(1, BATCH // max(len(P), 1))
        for done in range(0, spp, per_batch):
            s = min(per_batch, spp - done)
            batch = hook_values(ctx, self.hook, strategy, np.repeat(P, s, axis=0), np.repeat(frames, s, axis=0), rng)
            moments.add(batch.values.reshape(len(P), s, 3))
            stats["probe_rays"] += batch.probe_rays
            stats["zero_pdf_hits"] += batch.zero_pdf_hits
        return moments

    def _warnings(self, stats, ctx) -> tuple[str, ...]:
        zero = (f"{stats['zero_pdf_hits']} hits with f > 0 had p <= 0 and were dropped",) \
            if stats["zero_pdf_hits"] else ()
        return zero + ctx.warnings()

    def render(self, scene, profile, strategy, spp, seed, progress=False, threads=None) -> RenderResult:
        """The camera view: per-pixel mean, variance of the mean, batch means and the tail.

        Tiles of TILE x TILE pixels, each with its own random stream, run on `threads` threads
        (default: every core); the tiles, not the threads, fix the random numbers.
        """
        start = time.perf_counter()
        points, normals, mask, ctx = shading_points(scene, profile)
        h, w = mask.shape
        mean, var, m3 = np.zeros((h, w, 3)), np.zeros((h, w, 3)), np.zeros((h, w, 3))
        batches, largest = np.zeros((h, w, BATCHES, 3)), np.full((h, w, PER_PIXEL), -np.inf)
        tiles_x = -(-w // TILE)
        tiles = [(ty, tx) for ty in range(-(-h // TILE)) for tx in range(tiles_x)]

        def tile(t):
            ty, tx = t
            stats = {"probe_rays": 0, "zero_pdf_hits": 0}
            i, j = np.nonzero(mask[ty * TILE:(ty + 1) * TILE, tx * TILE:(tx + 1) * TILE])
            i, j = i + ty * TILE, j + tx * TILE
            if i.size:
                rng = rng_for(seed, scene.digest, profile.spec, self.name, strategy.name, ty * tiles_x + tx)
                m = self._moments(ctx, strategy, points[i, j], normals[i, j], i * w + j, int(spp), rng, stats)
                mean[i, j], var[i, j], m3[i, j] = m.mean, m.variance_of_mean(), m.third_moment_of_mean()
                batches[i, j], largest[i, j] = m.batch_means(), m.largest
            return stats

        with ThreadPoolExecutor(max(1, threads or os.cpu_count() or 1)) as pool:
            parts = list(tqdm(pool.map(tile, tiles), total=len(tiles), desc=f"{self.name} {scene.name}",
                              unit="tile", disable=not (progress and sys.stderr.isatty())))
        stats = {k: sum(p[k] for p in parts) for k in ("probe_rays", "zero_pdf_hits")}
        return RenderResult(mean=mean, var=var, mask=mask, spp=int(spp), seconds=time.perf_counter() - start,
                            probe_rays=stats["probe_rays"], warnings=self._warnings(stats, ctx),
                            extra=dict(ctx.describe(), strategy_hook=self.name), m3=m3, batches=batches,
                            **tail_fields(largest[mask], mean[mask].sum(axis=1)))

    def estimate_point(self, scene, profile, strategy, point, spp, seed) -> PointEstimate:
        """L_c(P) at a point on the object's surface from `spp` samples."""
        start = time.perf_counter()
        p = np.asarray(point, dtype=np.float64)
        n = surface_normal(scene.object, p)
        ctx = cached_context(scene, profile, p, p)
        rng = rng_for(seed, scene.digest, profile.spec, self.name, strategy.name, "point", *p.tolist())
        stats = {"probe_rays": 0, "zero_pdf_hits": 0}
        m = self._moments(ctx, strategy, p[None], n[None], np.zeros(1, dtype=np.int64), int(spp), rng, stats)
        return PointEstimate(value=m.mean[0], stderr=np.sqrt(m.variance_of_mean()[0]), samples=int(spp),
                             seconds=time.perf_counter() - start, probe_rays=stats["probe_rays"],
                             warnings=self._warnings(stats, ctx))
