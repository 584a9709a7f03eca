"""The fast implementation's entry points: one shading point, or a whole image (embreex).

Work is split into jobs (16 x 16 pixel tiles for an image, fixed-size sample
chunks for a point), each with its own random stream, run on a thread pool;
Embree releases the GIL, so the threads run in parallel. The job split, not
the thread count, fixes the random numbers.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from tqdm import tqdm

from impl_numpy.context import cached_context
from impl_numpy.estimator import sample_values
from impl_numpy.moments import Moments, PixelMoments
from impl_numpy.primary import shading_points
from impl_numpy.probes import shading_frames
from bssrdf_api.batches import BATCHES
from bssrdf_api.results import PointEstimate, RenderResult
from bssrdf_api.rng import rng_for
from bssrdf_api.tail import PER_PIXEL, tail_fields
from reference.surface import surface_normal
from bssrdf_api.errors import InputError

TILE = 16
CHUNK = 1 << 15  # samples per chunk of a point estimate (each with its own random stream)
BATCH = 1 << 13  # samples per estimator batch of a tile: their temporaries stay in cache


def _check(spp, seed) -> None:
    if int(spp) != spp or spp < 1:
        raise InputError("--spp", f"must be an integer >= 1, got {spp!r}")
    if int(seed) != seed or seed < 0:
        raise InputError("--seed", f"must be an integer >= 0, got {seed!r}")


def _workers(threads) -> int:
    return max(1, int(threads) if threads else (os.cpu_count() or 1))


def _run_batches(ctx, strategy, P, N, pixel, spp, rng, stats) -> PixelMoments:
    """`spp` samples at every point of P (m, 3) (row-major pixel indices `pixel`), in batches of about
    BATCH samples."""
    frames = shading_frames(N)
    moments = PixelMoments(pixel, spp)
    per_batch = max(1, BATCH // max(len(P), 1))
    rows = None  # every batch but the last has the same rows: repeated once
    for done in range(0, spp, per_batch):
        s = min(per_batch, spp - done)
        if rows is None or len(rows[0]) != s * len(P):
            rows = np.repeat(P, s, axis=0), np.repeat(frames, s, axis=0)
            for a in rows:
                a.flags.writeable = False
        batch = sample_values(ctx, strategy, *rows, rng)
        moments.add(batch.values.reshape(len(P), s, 3))
        stats["probe_rays"] += batch.probe_rays
        stats["shadow_rays"] += batch.shadow_rays
        stats["zero_pdf_hits"] += batch.zero_pdf_hits
    return moments


def _warnings(stats) -> tuple[str, ...]:
    if stats["zero_pdf_hits"]:
        return (f"{stats['zero_pdf_hits']} hits with f > 0 had p = 0 and were dropped",)
    return ()


def _merge(parts) -> dict:
    keys = ("probe_rays", "shadow_rays", "zero_pdf_hits")
    return {k: sum(p[k] for p in parts) for k in keys}


def estimate_point(scene, profile, strategy, point, spp, seed) -> PointEstimate:
    """Estimate L_c(P) at a point on the object's surface from `spp` samples."""
    start = time.perf_counter()
    _check(spp, seed)
    p = np.asarray(point, dtype=np.float64)
    n = surface_normal(scene.object, p)
    ctx = cached_context(scene, profile, p, p)
    chunks = list(range(0, spp, CHUNK))

    def job(i):
        n_i = min(CHUNK, spp - chunks[i])
        rng = rng_for(seed, scene.digest, profile.spec, strategy.name, "point", *p.tolist(), i)
        batch = sample_values(ctx, strategy, np.tile(p, (n_i, 1)), np.tile(shading_frames(n[None]), (n_i, 1, 1)), rng)
        moments = Moments(1)
        moments.add(batch.values[None])
        stats = {"probe_rays": batch.probe_rays, "shadow_rays": batch.shadow_rays,
                 "zero_pdf_hits": batch.zero_pdf_hits}
        return moments, stats

    total = Moments(1)
    with ThreadPoolExecutor(_workers(None)) as pool:
        parts = list(pool.map(job, range(len(chunks))))
    for moments, _ in parts:  # in chunk order: the result does not depend on the thread count
        total.merge(moments.count, moments.mean, moments.m2, moments.cross, moments.m3)
    stats = _merge([s for _, s in parts])
    stderr = np.sqrt(total.variance_of_mean()[0])
    return PointEstimate(value=total.mean[0], stderr=stderr, samples=int(spp),
                         seconds=time.perf_counter() - start, probe_rays=stats["probe_rays"],
                         warnings=_warnings(stats) + ctx.warnings())


def render(scene, profile, strategy, spp, seed, progress=False, threads=None) -> RenderResult:
    """Render the scene's camera view: per-pixel mean and variance of the mean (pixels unseen: 0, mask False)."""
    start = time.perf_counter()
    _check(spp, seed)
    points, normals, mask, ctx = shading_points(scene, profile)
    h, w = mask.shape
    mean, var, cov, m3 = (np.zeros((h, w, 3)) for _ in range(4))
    batches, largest = np.zeros((h, w, BATCHES, 3)), np.full((h, w, PER_PIXEL), -np.inf)
    tiles_x = -(-w // TILE)
    tiles = [(ty, tx) for ty in range(-(-h // TILE)) for tx in range(tiles_x)]
    ray_seconds_before = sum(s.ray_seconds[0] for s in ctx.ray_scenes())

    def job(tile):
        ty, tx = tile
        job_start = time.thread_time()  # CPU time of this job (the ray share's denominator)
        stats = {"probe_rays": 0, "shadow_rays": 0, "zero_pdf_hits": 0}
        rows, cols = slice(ty * TILE, (ty + 1) * TILE), slice(tx * TILE, (tx + 1) * TILE)
        i, j = np.nonzero(mask[rows, cols])
        i, j = i + ty * TILE, j + tx * TILE
        if i.size:
            rng = rng_for(seed, scene.digest, profile.spec, strategy.name, ty * tiles_x + tx)
            m = _run_batches(ctx, strategy, points[i, j], normals[i, j], i * w + j, int(spp), rng, stats)
            mean[i, j], var[i, j], cov[i, j] = m.mean, m.variance_of_mean(), m.covariance_of_mean()
            m3[i, j] = m.third_moment_of_mean()
            batches[i, j], largest[i, j] = m.batch_means(), m.largest
        stats["cpu_seconds"] = time.thread_time() - job_start
        return stats

    bar = tqdm(total=len(tiles), desc=f"embree {scene.name}", unit="tile",
               disable=not (progress and sys.stderr.isatty()))
    parts = []
    with ThreadPoolExecutor(_workers(threads)) as pool:
        for stats in pool.map(job, tiles):
            parts.append(stats)
            bar.update()
    bar.close()
    stats = _merge(parts)
    ray_seconds = sum(s.ray_seconds[0] for s in ctx.ray_scenes()) - ray_seconds_before
    extra = dict(ctx.describe(), shadow_rays=stats["shadow_rays"], ray_cpu_seconds=ray_seconds,
                 job_cpu_seconds=sum(p["cpu_seconds"] for p in parts), threads=_workers(threads))
    return RenderResult(mean=mean, var=var, mask=mask, spp=int(spp), seconds=time.perf_counter() - start,
                        probe_rays=stats["probe_rays"], warnings=_warnings(stats) + ctx.warnings(), extra=extra,
                        cov=cov, m3=m3, batches=batches, **tail_fields(largest[mask], mean[mask].sum(axis=1)))

