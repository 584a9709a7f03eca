"""Ground truth: Mitsuba 3's volumetric path tracer in the scene's geometry.

One camera ray per pixel centre, exactly the rays of `bssrdf_api.camera`
(so the image matches every other implementation pixel for pixel), traced by
``volpath`` through `Integrator.sample` in passes of at most `LANES` samples.
Per pixel, the sums of the samples and of their squares give the mean and the
variance of the mean, s^2 / n. The pixel value is volpath's outgoing radiance
with no factor applied; for the BSSRDF comparison it is L/pi (SPEC §1), and
tests/test_mitsuba_edges.py finds it equal to Chandrasekhar's exact radiance
of a half-space. `mask` marks the pixels whose camera ray first meets the
object's boundary. Russian roulette is off for albedos where Mitsuba's has
infinite variance (`scene_dict.rr_depth`).

Only what a scene needs is rendered: a scene that does not change along the
image's rows (the plane) is one row, repeated (`impl_mitsuba.strip`). A
render stops at `spp` samples per pixel, or, with `target_stderr`, once the
median relative standard error per pixel reaches it (`passes`).

Results go through a content-addressed cache (`impl_mitsuba.cache`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from bssrdf_api.camera import orthographic_rays
from bssrdf_api.errors import InputError
from bssrdf_api.results import RenderResult
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import HalfSpace
from impl_mitsuba import cache, strip as strips
from impl_mitsuba.halfspace import halfspace_box
from impl_mitsuba.passes import Schedule, run_passes
from impl_mitsuba.scene_dict import build_scene_dict, rr_depth
from impl_mitsuba.trace import trace_jit, trace_scalar
from impl_mitsuba.variant import choose_variant

# Bump when a change makes earlier cached files mean something else
# (3: boxes are watertight meshes, issue 12; the plane is a repeated row; target precision).
FORMAT = 3
STRIP_MODES = ("auto", "off")


@dataclass(frozen=True)
class Settings:
    """How the medium is traced: everything but the samples that changes the image."""

    max_depth: int = -1        # volpath depth, -1 unbounded (2 is single scattering)
    margin_scale: float = 1.0  # scales the half-space box (`impl_mitsuba.halfspace`)
    roulette: str = "auto"     # see `impl_mitsuba.scene_dict.rr_depth`
    strip: str = "auto"        # "auto": a row-invariant scene is one row, repeated; "off": every pixel

    def fields(self, medium) -> dict:
        return {"max_depth": self.max_depth, "margin_scale": self.margin_scale,
                "rr_depth": rr_depth(medium, self.roulette), "strip_mode": self.strip}


def _check(scene, medium, seed, settings: Settings):
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("--seed", f"must be an integer >= 0, got {seed!r}")
    if medium.boundary == "dielectric":
        # Mitsuba's volpath connects to a light only through null interfaces, and
        # a directional light cannot be hit: behind a smooth dielectric every
        # path is zero, and the "ground truth" would be a black image.
        raise InputError("medium.boundary", "dielectric:IOR cannot be rendered under directional lights "
                         "(volpath finds no path from the medium through a smooth interface to a delta light); "
                         "use boundary=null")
    if medium.boundary == "cycles" and isinstance(scene.object, MeshObject):
        raise InputError("medium.boundary", "cycles:IOR:ROUGHNESS needs a closed object without the mesh's grown "
                         "copy (impl_mitsuba.edge_safe_mesh): a box, the half-space or the sphere")
    if settings.max_depth == 0 or settings.max_depth < -1:
        raise InputError("max_depth", f"must be -1 (unbounded) or >= 1, got {settings.max_depth}")
    if settings.strip not in STRIP_MODES:
        raise InputError("strip", f"must be one of {', '.join(STRIP_MODES)}, got {settings.strip!r}")
    rr_depth(medium, settings.roulette)  # validates the mode


def versions() -> dict:
    import drjit
    import mitsuba
    return {"mitsuba": mitsuba.__version__, "drjit": drjit.__version__, "format": FORMAT}


def ground_truth_key(scene, medium, schedule: Schedule, seed, variant, settings: Settings = Settings()) -> str:
    """The cache key: every input that changes the image."""
    return cache.cache_key({"scene": scene.digest, "medium": medium.spec, **schedule.fields(), "seed": seed,
                            "variant": variant, "versions": versions(), **settings.fields(medium)})


def render_ground_truth(scene, medium, spp, seed, progress=False, cache_dir="default", max_depth=-1,
                        margin_scale=1.0, roulette="auto", strip="auto", target_stderr=None,
                        max_seconds=None) -> RenderResult:
    """Volumetric path-traced radiance of `medium` in `scene`, from the cache when possible.

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
    medium : impl_mitsuba.medium.Medium
    spp : int or None
        Samples per pixel, >= 2; with `target_stderr`, the most it may take (None: no cap).
    seed : int
        >= 0; the passes are seeded from (seed, samples done before the pass).
    progress : bool
        Show a progress bar with the current error and the time left (only on a terminal).
    cache_dir : path, "default" or None
        Where cached renders live; "default" is `cache.default_cache_dir()`, None disables the cache.
    max_depth, margin_scale, roulette, strip
        See `Settings`.
    target_stderr : float, optional
        Render until the median relative standard error per pixel is at most this.
    max_seconds : float, optional
        With `target_stderr`: stop after the pass that exceeds this; a render that stops short of
        its target carries a warning and is not cached.

    Returns
    -------
    RenderResult
        ``extra`` holds the metadata written to the EXR (and ``cache``: hit/miss/off).
    """
    schedule = Schedule.make(spp, target_stderr, max_seconds)
    settings = Settings(max_depth, margin_scale, roulette, strip)
    _check(scene, medium, seed, settings)
    variant, reason = choose_variant()
    key = ground_truth_key(scene, medium, schedule, seed, variant, settings)
    path = None if cache_dir is None else cache.cache_path(
        cache.default_cache_dir() if cache_dir == "default" else cache_dir, key)
    if path is not None:
        hit = cache.load_cached(path, key)
        if hit is not None:
            hit.extra["cache"] = "hit"
            return hit
    result = render_passes(scene, medium, schedule, seed, variant, progress, settings)
    result.extra.update(metadata(scene, medium, schedule, seed, settings, result)
                        | variant_fields(variant, reason) | {"cache_key": key})
    cacheable = path is not None and result.extra.get("target_reached", True)
    if cacheable:
        cache.store(path, result, result.extra)
    result.extra["cache"] = "miss" if cacheable else "off"
    return result


def variant_fields(variant: str, reason: str) -> dict:
    return {"variant": variant, "variant_reason": reason, "versions": versions()}


def scene_fields(scene, medium, settings: Settings) -> dict:
    fields = {"scene": scene.name, "scene_digest": scene.digest, "medium": medium.spec, **settings.fields(medium)}
    if isinstance(scene.object, HalfSpace):
        lo, hi, _ = halfspace_box(scene, medium, settings.margin_scale)
        fields["halfspace_box"] = {"min": lo.tolist(), "max": hi.tolist(), "margin_scale": settings.margin_scale}
    return fields


def result_fields(result: RenderResult) -> dict:
    return {"spp": result.spp, "seconds": result.seconds, "camera_rays": result.probe_rays,
            "warnings": list(result.warnings), **result.extra}


def metadata(scene, medium, schedule: Schedule, seed, settings: Settings, result: RenderResult) -> dict:
    """What a ground-truth EXR records about itself (the variant and the key are added beside it)."""
    return {"impl": "mitsuba-volpath", **scene_fields(scene, medium, settings), **schedule.fields(), "seed": seed,
            **result_fields(result), "pixel": "outgoing radiance = L/pi of the BSSRDF (SPEC §1)"}


def render_passes(scene, medium, spp, seed, variant, progress=False, settings: Settings = Settings(),
                  **overrides) -> RenderResult:
    """Render without the cache (the variant must be the one `choose_variant` set).

    `spp` is a sample count or a `passes.Schedule`; keyword `overrides` set single fields of
    `settings` (``margin_scale=2``, ``strip="off"``).
    """
    import mitsuba as mi
    mi.set_variant(variant)
    schedule = spp if isinstance(spp, Schedule) else Schedule.make(spp)
    settings = Settings(**{**settings.__dict__, **overrides})
    warnings = []
    strip = None
    if isinstance(scene.object, HalfSpace):
        lo, hi, box_warnings = halfspace_box(scene, medium, settings.margin_scale)
        warnings += box_warnings
        if settings.strip == "auto" and strips.invariant_rows(scene, lo, hi):
            strip = strips.strip_fields(scene.camera.resolution[1])
    mi_scene = mi.load_dict(build_scene_dict(scene, medium, settings.max_depth, settings.margin_scale,
                                             settings.roulette))
    origins, direction = orthographic_rays(scene.camera)
    h, w = origins.shape[:2]
    trace = trace_scalar if variant.startswith("scalar") else trace_jit
    start = time.perf_counter()
    mask = trace(mi_scene, origins.reshape(-1, 3), direction, 0, 0, intersect_only=True).reshape(h, w) > 0.5
    rays = origins[strip["row"]] if strip else origins.reshape(-1, 3)
    sums = run_passes(lambda k, s: trace(mi_scene, rays, direction, k, s), len(rays), schedule, seed,
                      trace is trace_scalar, progress=progress, label=f"volpath {scene.name}",
                      seen=mask[strip["row"]] if strip else mask.ravel())
    seconds = time.perf_counter() - start
    if sums.bad:
        warnings.append(f"{sums.bad} non-finite samples set to 0")
    extra = {}
    if schedule.target_stderr is not None:
        extra = {"target_reached": sums.reached, "relative_stderr": sums.relative_stderr}
        if not sums.reached:
            warnings.append(f"stopped at {sums.n} spp with median relative stderr {sums.relative_stderr:.3g} "
                            f"> target {schedule.target_stderr:g}")
    mean, var = sums.mean_and_variance()
    if strip:
        mean, var = strips.broadcast(mean, var, h)
        extra["strip"] = strip
    # float32, as stored in the EXR: a cached and a fresh result are the same numbers
    mean, var = (a.astype(np.float32).astype(np.float64).reshape(h, w, 3) for a in (mean, var))
    return RenderResult(mean=mean, var=var, mask=mask, spp=sums.n, seconds=seconds,
                        probe_rays=sums.n * len(rays), warnings=tuple(warnings), extra=extra)
