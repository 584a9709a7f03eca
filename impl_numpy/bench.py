"""Speed figures of the fast path (issue 3, item 5): one function per figure, all on one scene.

- probe throughput: the multi-hit query on probe segments of the scene's
  image (mis-uniform/mis/all), Mrays/s counting every cast and re-cast;
- the same segments and mesh through Mitsuba's LLVM `ray_intersect_preliminary`;
- samples per second of a whole render, per strategy;
- the share of a render's CPU time spent inside Embree calls (thread CPU
  time: blind to other processes and to waits for the GIL);
- weight MIS / single lobe time on `skin`;
- embree samples/s over the reference's on the same render.

Times are the best of `repeats` runs (the least disturbed by other work).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from impl_numpy.embree_scene import intersect, to_local
from impl_numpy.multi_hit import probe_hits
from impl_numpy.primary import shading_points
from impl_numpy.probes import sample_probes, shading_frames
from impl_numpy.render import render
from reference.profile import parse_profile
from bssrdf_api.rng import rng_for
from reference.strategy import AXIS_PMFS, HIT_MODES, LOBE_MODES, Strategy
from bssrdf_api.scene import Box, Sphere

DEFAULT = Strategy("mis-uniform", "mis", "all")
MITSUBA_TIMEOUT_S = 300


def all_strategies() -> list[Strategy]:
    return [Strategy(a, l, h) for a in AXIS_PMFS for l in LOBE_MODES for h in HIT_MODES] + [Strategy.uniform_disk()]


def _best(fn, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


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
        seconds, out = _best(lambda: probe_hits(ctx.object, origins, directions, lengths, pool), repeats)
    casts = out[3]
    o32, d32, t32 = to_local(ctx.object, origins), directions.astype(np.float32), lengths.astype(np.float32)
    with ThreadPoolExecutor(threads) as pool:
        query, _ = _best(lambda: intersect(ctx.object, o32, d32, t32, pool), repeats)
    return {"casts": casts, "crossings": len(out[0]), "seconds": seconds, "mrays_per_s": casts / seconds / 1e6,
            "query_rays": len(origins), "query_seconds": query, "query_mrays_per_s": len(origins) / query / 1e6}


def mitsuba_throughput(ctx, origins, directions, lengths, threads: int = 1) -> tuple[float | None, str | None, dict]:
    """Mitsuba LLVM's Mrays/s on the same mesh and segments, or None and why not."""
    try:
        from impl_mitsuba.variant import LIBLLVM_ENV, select_variant
    except ImportError as exc:
        return None, f"impl_mitsuba.variant unavailable ({exc})", {}
    variant, reason, libllvm = select_variant(("llvm_ad_rgb",))
    if variant != "llvm_ad_rgb":
        return None, reason, {}
    env = dict(os.environ)
    if libllvm:
        env[LIBLLVM_ENV] = libllvm
    mesh = ctx.mesh
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rays.npz"
        solid, at = mesh.solid, ctx.object.origin
        shape = ({"center": solid.center - at, "radius": solid.radius} if isinstance(solid, Sphere)
                 else {"min": solid.min - at, "max": solid.max - at} if isinstance(solid, Box) else {})
        np.savez(path, vertices=mesh.vertices - ctx.object.origin, faces=mesh.faces, normals=mesh.normals,
                 chord_error=mesh.chord_error, origins=origins - ctx.object.origin, directions=directions,
                 lengths=lengths, offset=ctx.object.offset, **shape)
        try:
            done = subprocess.run([sys.executable, "-m", "impl_numpy.mitsuba_rays", variant, str(path), str(threads)],
                                  capture_output=True, text=True, env=env, timeout=MITSUBA_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return None, f"Mitsuba multi-hit timed out after {MITSUBA_TIMEOUT_S} s", {}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
        return None, f"Mitsuba multi-hit failed: {last}", {}
    out = json.loads(done.stdout.strip().splitlines()[-1])
    out["query_mrays_per_s"] = out["query_rays"] / out["query_seconds"] / 1e6
    out["embreex_over_mitsuba_interleaved"] = out["seconds"] / out["embreex_seconds_interleaved"]
    return out["casts"] / out["seconds"] / 1e6, None, out


def render_speed(scene, profile, strategy, spp, seed, threads, repeats=2) -> dict:
    """Samples/s of a whole render (best wall time of `repeats`), its CPU time and ray time share."""
    best, cpu = None, np.inf
    for _ in range(repeats):
        start = time.process_time()
        r = render(scene, profile, strategy, spp, seed, threads=threads)
        cpu = min(cpu, time.process_time() - start)
        if best is None or r.seconds < best.seconds:
            best = r
    samples = int(best.mask.sum()) * spp
    return {"samples": samples, "seconds": best.seconds, "cpu_seconds": cpu, "samples_per_s": samples / best.seconds,
            "ray_time_share": best.extra["ray_cpu_seconds"] / best.extra["job_cpu_seconds"]}


def weight_mis_ratio(scene, spp, seed, threads, repeats=5) -> tuple[float, dict]:
    """CPU time per sample of weight MIS over single lobe on `skin`, the two renders interleaved.

    CPU time (all threads of this process) rather than wall time, and
    interleaving, keep other processes' load out of the ratio.
    """
    skin = parse_profile("skin")
    strategies = {"mis": DEFAULT, "single": Strategy("mis-uniform", "single", "all")}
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


def run_bench(scene, profile, spp=16, probe_spp=64, seed=0, threads=None, mitsuba=True) -> dict:
    """Every figure of `bssrdf-bench bench`, with the details behind them."""
    threads = threads or os.cpu_count() or 1
    ctx, o, d, length = probe_segments(scene, profile, probe_spp, seed)
    probe = embree_throughput(ctx, o, d, length, threads, repeats=5)
    mitsuba_mrays, why, mitsuba_detail = mitsuba_throughput(ctx, o, d, length, threads) if mitsuba \
        else (None, "skipped (--no-mitsuba)", {})
    speeds = {s.name: render_speed(scene, profile, s, spp, seed, threads) for s in all_strategies()}
    mis_ratio, skin = weight_mis_ratio(scene, 4 * spp, seed, threads)  # longer renders: a steadier ratio
    ref = reference_speed(scene, profile, DEFAULT, spp, seed)
    # The reference vectorises a pixel's samples, so its cost per sample falls with spp:
    # the speedup is also given at 1 sample per pixel, where its per-pixel overhead dominates.
    ref_1 = reference_speed(scene, profile, DEFAULT, 1, seed)
    fast_1 = render_speed(scene, profile, DEFAULT, 1, seed, threads)
    return {
        "probe_mrays_per_s": probe["mrays_per_s"],
        "mitsuba_mrays_per_s": mitsuba_mrays,
        **({"mitsuba_unavailable": why} if mitsuba_mrays is None else
           {"probe_speedup_vs_mitsuba": mitsuba_detail["embreex_over_mitsuba_interleaved"]}),
        "samples_per_s": {name: s["samples_per_s"] for name, s in speeds.items()},
        "ray_time_share": speeds[DEFAULT.name]["ray_time_share"],
        "weight_mis_time_ratio": mis_ratio,
        "speedup_vs_reference": speeds[DEFAULT.name]["samples_per_s"] / ref["samples_per_s"],
        "details": {"scene": scene.name, "profile": profile.spec, "spp": spp, "probe_spp": probe_spp,
                    "threads": threads, "triangles": int(len(ctx.mesh.faces)), "probe": probe,
                    "mitsuba": mitsuba_detail, "reference": ref, "reference_1spp": ref_1, "embree_1spp": fast_1,
                    "speedup_vs_reference_1spp": fast_1["samples_per_s"] / ref_1["samples_per_s"],
                    "skin_mis": skin["mis"], "skin_single": skin["single"],
                    "renders": speeds},
    }
