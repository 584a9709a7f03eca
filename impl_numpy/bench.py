"""Speed figures of the fast path (issues 3 and 15): one function per figure, all on one scene.

- probe throughput: the multi-hit query on probe segments of the scene's
  image (mis-uniform/mis/all), Mrays/s counting every cast and re-cast;
- samples per second of a whole render, per strategy, and the CPU time per
  sample spent outside Embree calls;
- the share of a render's CPU time spent inside Embree calls (thread CPU
  time: blind to other processes and to waits for the GIL), and the samples
  per second that its ray time alone would allow;
- weight MIS / single lobe time on `skin`;
- embree samples/s over the reference's on the same render.

Mitsuba's figures on the same segments are the `bench` command's
(`bssrdf_bench/mitsuba_rays.py`): this package does not import Mitsuba.
Times are the best of `repeats` runs (the least disturbed by other work);
every kernel is compiled (numba) by a warm-up render before any timing.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from bssrdf_api.mesh import MeshObject
from bssrdf_api.rng import rng_for
from impl_numpy.embree_scene import intersect, to_local
from impl_numpy.multi_hit import probe_hits
from impl_numpy.primary import shading_points
from impl_numpy.probes import sample_probes, shading_frames
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import AXIS_PMFS, HIT_MODES, LOBE_MODES, Strategy

DEFAULT = Strategy("mis-uniform", "mis", "all")
SINGLE = Strategy("mis-uniform", "single", "all")


def all_strategies() -> list[Strategy]:
    return [Strategy(a, l, h) for a in AXIS_PMFS for l in LOBE_MODES for h in HIT_MODES] + [Strategy.uniform_disk()]


def _best(fn, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def warm_up(scene, profiles, seed: int = 0, threads: int | None = None) -> None:
    """One 1-spp render per strategy and profile: compiles (or loads from numba's cache) every kernel."""
    for profile in profiles:
        for strategy in all_strategies():
            render(scene, profile, strategy, 1, seed, threads=threads)


def probe_segments(scene, profile, spp: int, seed: int):
    """The Embree context and `spp` probe segments per seen pixel: (ctx, origins, directions, lengths)."""
    points, normals, mask, ctx = shading_points(scene, profile)
    P, N = np.repeat(points[mask], spp, axis=0), np.repeat(normals[mask], spp, axis=0)
    u = rng_for(seed, scene.digest, profile.spec, "bench").random((len(P), 4))
    probes = sample_probes(profile, DEFAULT, P, shading_frames(N), u)
    return ctx, probes.start, probes.axis, probes.length


def embree_throughput(ctx, origins, directions, lengths, threads: int, repeats: int = 3) -> dict:
    """Multi-hit casts per second through embreex, the batch spread over `threads`."""
    with ThreadPoolExecutor(threads) as pool:
        probe_hits(ctx.object, origins[:1024], directions[:1024], lengths[:1024], pool)  # compiles the loop
        seconds, out = _best(lambda: probe_hits(ctx.object, origins, directions, lengths, pool), repeats)
    casts = out.casts
    o32, d32, t32 = to_local(ctx.object, origins), directions.astype(np.float32), lengths.astype(np.float32)
    with ThreadPoolExecutor(threads) as pool:
        query, _ = _best(lambda: intersect(ctx.object, o32, d32, t32, pool), repeats)
    return {"casts": casts, "crossings": len(out.ray), "seconds": seconds, "mrays_per_s": casts / seconds / 1e6,
            "query_rays": len(origins), "query_seconds": query, "query_mrays_per_s": len(origins) / query / 1e6}


def render_figures(result, cpu_seconds: float) -> dict:
    """The per-sample figures of one render (`RenderResult`) that took `cpu_seconds` of process CPU time.

    - ``ray_time_share``: CPU time inside Embree calls over the jobs' CPU time (both thread time);
    - ``outside_embree_us_per_sample``: ``cpu_seconds (1 - ray_time_share) / samples``, in us;
    - ``ray_only_bound_samples_per_s``: samples / (ray CPU seconds / threads), the rate if all but
      the Embree calls cost nothing, every thread inside Embree.
    """
    samples = int(result.mask.sum()) * result.spp
    ray, jobs, threads = result.extra["ray_cpu_seconds"], result.extra["job_cpu_seconds"], result.extra["threads"]
    share = ray / jobs
    return {"samples": samples, "seconds": result.seconds, "cpu_seconds": cpu_seconds,
            "samples_per_s": samples / result.seconds, "ray_time_share": share,
            "outside_embree_us_per_sample": cpu_seconds * (1.0 - share) / samples * 1e6,
            "rays_per_sample": (result.probe_rays + result.extra["shadow_rays"]) / samples,
            "ray_only_bound_samples_per_s": samples * threads / ray if ray > 0 else float("inf")}


def render_speed(scene, profile, strategy, spp, seed, threads, repeats=2) -> dict:
    """`render_figures` of the render with the least process CPU time of `repeats`."""
    best = None
    for _ in range(repeats):
        start = time.process_time()
        r = render(scene, profile, strategy, spp, seed, threads=threads)
        figures = render_figures(r, time.process_time() - start)
        if best is None or figures["cpu_seconds"] < best["cpu_seconds"]:
            best = figures
    return best


def weight_mis_ratio(scene, spp, seed, threads, repeats=9) -> tuple[float, dict]:
    """CPU time per sample of weight MIS over single lobe on `skin`, the two renders interleaved.

    CPU time (all threads of this process) rather than wall time, and
    interleaving, keep other processes' load out of the ratio.
    """
    skin = parse_profile("skin")
    strategies = {"mis": DEFAULT, "single": SINGLE}
    runs = {k: [] for k in strategies}
    for _ in range(repeats):
        for k, s in strategies.items():
            runs[k].append(render_speed(scene, skin, s, spp, seed, threads, repeats=1))
    best = {k: min(r, key=lambda x: x["cpu_seconds"]) for k, r in runs.items()}
    per_sample = {k: b["cpu_seconds"] / b["samples"] for k, b in best.items()}
    return per_sample["mis"] / per_sample["single"], best


def reference_speed(scene, profile, strategy, spp, seed) -> dict:
    from reference.render import render as reference_render

    r = reference_render(scene, profile, strategy, spp, seed)
    samples = int(r.mask.sum()) * spp
    return {"samples": samples, "seconds": r.seconds, "samples_per_s": samples / r.seconds}


def run_bench(scene, profile, spp=256, probe_spp=64, seed=0, threads=None, segments=None) -> dict:
    """Every embree figure of `bssrdf-bench bench`, with the details behind them.

    `segments` is `probe_segments`' output when the caller already made it (to time
    another engine on the very same rays).
    """
    threads = threads or os.cpu_count() or 1
    warm_up(scene, [profile, parse_profile("skin")], seed, threads)
    ctx, o, d, length = segments or probe_segments(scene, profile, probe_spp, seed)
    probe = embree_throughput(ctx, o, d, length, threads, repeats=5)
    speeds = {s.name: render_speed(scene, profile, s, spp, seed, threads) for s in all_strategies()}
    mis_ratio, skin = weight_mis_ratio(scene, spp, seed, threads)
    ref = None if isinstance(scene.object, MeshObject) else reference_speed(scene, profile, DEFAULT, spp, seed)
    main = speeds[DEFAULT.name]
    return {
        "probe_mrays_per_s": probe["mrays_per_s"],
        "samples_per_s": {name: s["samples_per_s"] for name, s in speeds.items()},
        "outside_embree_us_per_sample": {name: s["outside_embree_us_per_sample"] for name, s in speeds.items()},
        "ray_time_share": main["ray_time_share"],
        "ray_only_bound_samples_per_s": main["ray_only_bound_samples_per_s"],
        "weight_mis_time_ratio": mis_ratio,
        "speedup_vs_reference": None if ref is None else main["samples_per_s"] / ref["samples_per_s"],  # a mesh: none
        "details": {"scene": scene.name, "profile": profile.spec, "spp": spp, "probe_spp": probe_spp,
                    "threads": threads, "triangles": int(len(ctx.mesh.faces)), "probe": probe,
                    "reference": ref, "skin_mis": skin["mis"], "skin_single": skin["single"], "renders": speeds},
    }
