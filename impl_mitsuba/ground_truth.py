"""Ground truth: Mitsuba 3's volumetric path tracer in the scene's geometry.

One camera ray per pixel centre, exactly the rays of `bssrdf_api.camera`
(so the image matches every other implementation pixel for pixel), traced by
``volpath`` through `Integrator.sample` in passes of at most `LANES` samples.
Per pixel, the sums of the samples and of their squares give the mean and the
variance of the mean, s^2 / n. The pixel value is the outgoing radiance, which
for the BSSRDF comparison is L/pi (SPEC §1). `mask` marks the pixels whose
camera ray first meets the object's boundary. Russian roulette is off for
albedos where Mitsuba's has infinite variance (`scene_dict.rr_depth`).

Results go through a content-addressed cache (`impl_mitsuba.cache`).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from tqdm import tqdm

from impl_mitsuba import cache
from impl_mitsuba.halfspace import halfspace_box
from impl_mitsuba.scene_dict import build_scene_dict, rr_depth
from impl_mitsuba.variant import choose_variant
from bssrdf_api.camera import orthographic_rays
from bssrdf_api.results import RenderResult
from bssrdf_api.errors import InputError
from bssrdf_api.scene import HalfSpace

# Bump when a change makes earlier cached files mean something else.
FORMAT = 2
LANES = 1 << 20  # samples per JIT pass (the pass split seeds the samples: changing it needs a new FORMAT)


def _check(scene, medium, spp, seed, max_depth, roulette):
    if isinstance(spp, bool) or not isinstance(spp, int) or spp < 2:
        raise InputError("--spp", f"must be an integer >= 2 (the variance needs two samples), got {spp!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("--seed", f"must be an integer >= 0, got {seed!r}")
    if medium.boundary == "dielectric":
        # Mitsuba's volpath connects to a light only through null interfaces, and
        # a directional light cannot be hit: behind a smooth dielectric every
        # path is zero, and the "ground truth" would be a black image.
        raise InputError("medium.boundary", "dielectric:IOR cannot be rendered under directional lights "
                         "(volpath finds no path from the medium through a smooth interface to a delta light); "
                         "use boundary=null")
    if max_depth == 0 or max_depth < -1:
        raise InputError("max_depth", f"must be -1 (unbounded) or >= 1, got {max_depth}")
    rr_depth(medium, roulette)  # validates the mode


def versions() -> dict:
    import drjit
    import mitsuba
    return {"mitsuba": mitsuba.__version__, "drjit": drjit.__version__, "format": FORMAT}


def ground_truth_key(scene, medium, spp, seed, variant, max_depth=-1, margin_scale=1.0, roulette="auto") -> str:
    """The cache key: every input that changes the image."""
    return cache.cache_key({"scene": scene.digest, "medium": medium.spec, "spp": spp, "seed": seed,
                            "variant": variant, "versions": versions(), "max_depth": max_depth,
                            "margin_scale": margin_scale, "rr_depth": rr_depth(medium, roulette)})


def render_ground_truth(scene, medium, spp, seed, progress=False, cache_dir="default", max_depth=-1,
                        margin_scale=1.0, roulette="auto") -> RenderResult:
    """Volumetric path-traced radiance of `medium` in `scene`, from the cache when possible.

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
    medium : impl_mitsuba.medium.Medium
    spp : int
        Samples per pixel, >= 2.
    seed : int
        >= 0; the passes are seeded from (seed, pass index).
    progress : bool
        Show a progress bar over samples (only on a terminal).
    cache_dir : path, "default" or None
        Where cached renders live; "default" is `cache.default_cache_dir()`, None disables the cache.
    max_depth : int
        ``volpath`` depth, -1 unbounded (2 is single scattering).
    margin_scale : float
        Scales the half-space box (`impl_mitsuba.halfspace`).
    roulette : str
        "auto" (default), "mitsuba" or "off": see `impl_mitsuba.scene_dict.rr_depth`.

    Returns
    -------
    RenderResult
        ``extra`` holds the metadata written to the EXR (and ``cache``: hit/miss/off).
    """
    _check(scene, medium, spp, seed, max_depth, roulette)
    variant, reason = choose_variant()
    key = ground_truth_key(scene, medium, spp, seed, variant, max_depth, margin_scale, roulette)
    if cache_dir is not None:
        path = cache.cache_path(cache.default_cache_dir() if cache_dir == "default" else cache_dir, key)
        hit = cache.load_cached(path, key)
        if hit is not None:
            hit.extra["cache"] = "hit"
            return hit
    result = render_passes(scene, medium, spp, seed, variant, progress, max_depth, margin_scale, roulette)
    result.extra.update(metadata(scene, medium, spp, seed, variant, reason, key, max_depth, margin_scale, roulette,
                                 result))
    if cache_dir is not None:
        cache.store(path, result, result.extra)
    result.extra["cache"] = "miss" if cache_dir is not None else "off"
    return result


def metadata(scene, medium, spp, seed, variant, reason, key, max_depth, margin_scale, roulette, result) -> dict:
    """What a ground-truth EXR records about itself."""
    meta = {"impl": "mitsuba-volpath", "cache_key": key, "scene": scene.name, "scene_digest": scene.digest,
            "medium": medium.spec, "spp": spp, "seed": seed, "variant": variant, "variant_reason": reason,
            "versions": versions(), "max_depth": max_depth, "rr_depth": rr_depth(medium, roulette),
            "seconds": result.seconds, "camera_rays": result.probe_rays, "warnings": list(result.warnings),
            "pixel": "outgoing radiance = L/pi of the BSSRDF (SPEC §1)"}
    if isinstance(scene.object, HalfSpace):
        lo, hi, _ = halfspace_box(scene, medium, margin_scale)
        meta["halfspace_box"] = {"min": lo.tolist(), "max": hi.tolist(), "margin_scale": margin_scale}
    return meta


def pass_seed(seed: int, index: int) -> int:
    """A 32-bit sampler seed for pass `index` (SeedSequence: independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0])


def render_passes(scene, medium, spp, seed, variant, progress=False, max_depth=-1, margin_scale=1.0,
                  roulette="auto") -> RenderResult:
    """Render without the cache (the variant must be the one `choose_variant` set)."""
    import mitsuba as mi
    mi.set_variant(variant)
    warnings = []
    if isinstance(scene.object, HalfSpace):
        warnings += halfspace_box(scene, medium, margin_scale)[2]
    mi_scene = mi.load_dict(build_scene_dict(scene, medium, max_depth, margin_scale, roulette))
    origins, direction = orthographic_rays(scene.camera)
    h, w = origins.shape[:2]
    origins = origins.reshape(-1, 3)
    trace = trace_scalar if variant.startswith("scalar") else trace_jit
    start = time.perf_counter()
    mask = trace(mi_scene, origins, direction, 0, 0, intersect_only=True) > 0.5
    s1 = np.zeros((origins.shape[0], 3))
    s2 = np.zeros_like(s1)
    per_pass = 1 if trace is trace_scalar else max(1, min(spp, LANES // origins.shape[0]))
    bad = 0
    show = progress and sys.stderr.isatty()
    with tqdm(total=spp, unit="spp", desc=f"volpath {scene.name}", disable=not show) as bar:
        done = 0
        while done < spp:
            k = min(per_pass, spp - done)
            values = trace(mi_scene, origins, direction, k, pass_seed(seed, done)).astype(np.float64)
            finite = np.isfinite(values)
            bad += int(np.count_nonzero(~finite.all(axis=-1)))
            values = np.where(finite, values, 0.0)
            s1 += values.sum(axis=0)
            s2 += (values * values).sum(axis=0)
            done += k
            bar.update(k)
    seconds = time.perf_counter() - start
    if bad:
        warnings.append(f"{bad} non-finite samples set to 0")
    mean = s1 / spp
    var = np.maximum(s2 - spp * mean * mean, 0.0) / (spp * (spp - 1.0))
    # float32, as stored in the EXR: a cached and a fresh result are the same numbers
    mean, var = (a.astype(np.float32).astype(np.float64) for a in (mean, var))
    return RenderResult(mean=mean.reshape(h, w, 3), var=var.reshape(h, w, 3), mask=mask.reshape(h, w),
                        spp=spp, seconds=seconds, probe_rays=spp * origins.shape[0], warnings=tuple(warnings),
                        extra={})


def trace_jit(mi_scene, origins, direction, k, seed, intersect_only=False):
    """k samples of every pixel as one wavefront: shape (k, P, 3); or the mask (P,)."""
    import drjit as dr
    import mitsuba as mi
    n_pix = origins.shape[0]
    lanes = n_pix * max(k, 1)
    pixel = dr.arange(mi.UInt32, lanes) % n_pix
    o = mi.Point3f(*(dr.gather(mi.Float, mi.Float(origins[:, i]), pixel) for i in range(3)))
    ray = mi.Ray3f(o, mi.Vector3f(*direction.tolist()))
    if intersect_only:
        si = mi_scene.ray_intersect(ray)
        return np.array(si.is_valid() & si.is_medium_transition(), dtype=np.float64)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(dr.opaque(mi.UInt32, seed), lanes)
    radiance, _, _ = mi_scene.integrator().sample(mi_scene, sampler, mi.RayDifferential3f(ray), None, True)
    return np.array(radiance).T.reshape(k, n_pix, 3)


def trace_scalar(mi_scene, origins, direction, k, seed, intersect_only=False):
    """The same with scalar variants: one Python call per ray (slow)."""
    import mitsuba as mi
    d = mi.Vector3f(*direction.tolist())
    if intersect_only:
        out = np.zeros(origins.shape[0])
        for p, o in enumerate(origins):
            si = mi_scene.ray_intersect(mi.Ray3f(mi.Point3f(*o.tolist()), d))
            out[p] = float(si.is_valid() and si.is_medium_transition())
        return out
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, 1)
    integrator = mi_scene.integrator()
    out = np.zeros((k, origins.shape[0], 3))
    for s in range(k):
        for p, o in enumerate(origins):
            ray = mi.RayDifferential3f(mi.Ray3f(mi.Point3f(*o.tolist()), d))
            radiance, _, _ = integrator.sample(mi_scene, sampler, ray, None, True)
            out[s, p] = np.array(radiance)
            sampler.advance()
    return out
