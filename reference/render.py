"""The reference implementation's entry points: one shading point, or a whole image.

Pixels are visited one by one (this is the readable specification, not the
fast path); the samples of a pixel are vectorised. Random streams are per
16 x 16 pixel tile (docs/ARCHITECTURE.md), so any split of the work gives the
same image.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from tqdm import tqdm

from bssrdf_api.camera import orthographic_rays
from bssrdf_api.batches import BATCHES, batch_means
from bssrdf_api.tail import PER_PIXEL, keep_largest, tail_fields
from reference.estimator import sample_contributions
from reference.profile import Profile
from bssrdf_api.results import PointEstimate, RenderResult
from bssrdf_api.rng import rng_for
from reference.shapes import line_crossings
from reference.strategy import Strategy
from reference.surface import surface_normal
from bssrdf_api.scene import Scene

TILE = 16


def estimate_point(scene: Scene, profile: Profile, strategy: Strategy, point, spp: int, seed: int) -> PointEstimate:
    """Estimate L_c(P) at a point on the object's surface from `spp` samples."""
    start = time.perf_counter()
    p = np.asarray(point, dtype=np.float64) + 0.0  # -0.0 and 0.0 are the same point (and the same stream)
    n = surface_normal(scene.object, p)
    rng = rng_for(seed, scene.digest, profile.spec, strategy.name, "point", *p.tolist())
    samples = sample_contributions(scene, profile, strategy, p, n, spp, rng)
    return PointEstimate(value=samples.mean(axis=0), stderr=samples.std(axis=0, ddof=1) / np.sqrt(spp),
                         samples=spp, seconds=time.perf_counter() - start, probe_rays=spp,
                         warnings=_nonfinite_warning(samples))


def primary_hits(scene: Scene):
    """First crossing of every camera ray: points (H, W, 3), normals (H, W, 3), mask (H, W)."""
    origins, view = orthographic_rays(scene.camera)
    shape = origins.shape[:2]
    o = origins.reshape(-1, 3)
    t, normals = line_crossings(scene.object, o, np.broadcast_to(view, o.shape))
    t_first = np.where(t[:, 0] > 0, t[:, 0], t[:, 1])  # a camera inside the object sees the exit
    mask = np.isfinite(t_first) & (t_first > 0)
    which = np.where(t[:, 0] > 0, 0, 1)
    n = normals[np.arange(len(o)), which]
    points = o + np.where(mask, t_first, 0.0)[:, None] * view
    return points.reshape(*shape, 3), n.reshape(*shape, 3), mask.reshape(shape)


def render(scene: Scene, profile: Profile, strategy: Strategy, spp: int, seed: int,
           progress: bool = False, threads=None) -> RenderResult:
    """Render the scene's camera view: per-pixel mean, variance and third moment of the mean, batch means and
    largest samples."""
    start = time.perf_counter()
    points, normals, mask = primary_hits(scene)
    h, w = mask.shape
    mean = np.zeros((h, w, 3))
    var = np.zeros((h, w, 3))
    cov = np.zeros((h, w, 3))  # covariance of the mean between channels R-G, R-B, G-B
    m3 = np.zeros((h, w, 3))   # third central moment of the samples / spp^2 (scaled as the mean's)
    batches, largest = np.zeros((h, w, BATCHES, 3)), np.full((h, w, PER_PIXEL), -np.inf)
    record = {}  # the smallest axis denominator over the image (reference.estimator)
    tiles_x = -(-w // TILE)
    tiles = [(ty, tx) for ty in range(-(-h // TILE)) for tx in range(tiles_x)]
    bar = tqdm(total=int(mask.sum()), desc=f"reference {scene.name}", unit="px",
               disable=not (progress and sys.stderr.isatty()))
    for ty, tx in tiles:
        rng = rng_for(seed, scene.digest, profile.spec, strategy.name, ty * tiles_x + tx)
        for i in range(ty * TILE, min((ty + 1) * TILE, h)):
            for j in range(tx * TILE, min((tx + 1) * TILE, w)):
                if not mask[i, j]:
                    continue
                s = sample_contributions(scene, profile, strategy, points[i, j], normals[i, j], spp, rng, record)
                mean[i, j] = s.mean(axis=0)
                var[i, j] = s.var(axis=0, ddof=1) / spp if spp > 1 else np.inf  # undefined from one sample
                cov[i, j] = _channel_covariance(s) / spp if spp > 1 else np.inf
                m3[i, j] = ((s - mean[i, j]) ** 3).sum(axis=0) / float(spp) ** 3
                batches[i, j] = batch_means(s[None], np.array([i * w + j]), spp)[0]
                largest[i, j] = keep_largest(None, s.sum(axis=1)[None])[0]
                bar.update()
    bar.close()
    return RenderResult(mean=mean, var=var, mask=mask, spp=spp, seconds=time.perf_counter() - start,
                        probe_rays=int(mask.sum()) * spp, warnings=_nonfinite_warning(mean),
                        cov=cov, m3=m3, batches=batches, min_denominator=_finite_or_none(record.get("min_denominator")),
                        **tail_fields(largest[mask], mean[mask].sum(axis=1)))


def _finite_or_none(x) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def _channel_covariance(s) -> np.ndarray:
    """Sample covariance of the channel pairs (R, G), (R, B), (G, B) of samples s (spp, 3)."""
    c = np.cov(s, rowvar=False)
    return np.array([c[0, 1], c[0, 2], c[1, 2]])


def _nonfinite_warning(values) -> tuple[str, ...]:
    bad = int(np.sum(~np.isfinite(values)))
    return (f"{bad} non-finite values",) if bad else ()

