"""Speed of the fast path (issues 3 and 15), one benchmark per figure of `bssrdf-bench bench`.

Small workloads, so that `make test` (``--benchmark-disable``: one round each)
stays quick; `make bench` times them for real. The figures that are ratios go
to ``extra_info``; no test asserts a time.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from bssrdf_api.rng import rng_for
from bssrdf_bench.mitsuba_rays import mitsuba_throughput
from impl_numpy import embree_scene
from impl_numpy.bench import DEFAULT, embree_throughput, probe_segments, render_figures, warm_up
from impl_numpy.estimator import sample_values
from impl_numpy.primary import shading_points
from impl_numpy.probes import shading_frames
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.render import render as reference_render
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene

THREADS = os.cpu_count() or 1
MAIN = ("mis-uniform/mis/all", "mis-pbrt/single/uniform-one", "normal/mis/reservoir-4", "uniform-disk")


def _crop(name: str, pixels: int):
    return load_scene(name).with_resolution((pixels, pixels))


@pytest.fixture(scope="module")
def segments():
    return probe_segments(_crop("sphere", 32), parse_profile("gaussian:v=0.01"), 32, 0)


def test_probe_ray_throughput(benchmark, segments):
    """(a) multi-hit casts through embreex, spread over every core."""
    out = benchmark(lambda: embree_throughput(*segments, THREADS, repeats=1))
    benchmark.extra_info.update(casts=out["casts"], mrays_per_s=out["mrays_per_s"])
    assert out["crossings"] > 0


def test_mitsuba_llvm_throughput(benchmark, segments):
    """(b) the same segments and mesh through Mitsuba LLVM `ray_intersect_preliminary` (a subprocess)."""
    mrays, why, detail = benchmark.pedantic(lambda: mitsuba_throughput(*segments, THREADS), rounds=1, iterations=1)
    if mrays is None:
        pytest.skip(f"Mitsuba LLVM unavailable: {why}")
    embree = embree_throughput(*segments, THREADS)
    benchmark.extra_info.update(mitsuba_mrays_per_s=mrays, embree_mrays_per_s=embree["mrays_per_s"],
                                ratio_interleaved=detail["embreex_over_mitsuba_interleaved"])
    # The same loop (multi_hit.probe_hits) and segments: only the engine answering the queries differs.
    assert abs(detail["crossings"] - embree["crossings"]) <= 1e-3 * embree["crossings"]


@pytest.fixture(scope="module")
def corner():
    scene, profile = _crop("corner", 32), parse_profile("gaussian:v=0.01")
    warm_up(scene, [profile, parse_profile("skin")], threads=THREADS)  # numba kernels compiled before timing
    return scene, profile


@pytest.mark.parametrize("strategy", MAIN)
def test_samples_per_second(benchmark, corner, strategy):
    """(c), (d) and issue 15's `outside_embree_us_per_sample`: a whole render per strategy; samples/s,
    the share of thread time inside Embree, and the process CPU time per sample outside it."""
    scene, profile = corner
    runs = []

    def timed():
        start = time.process_time()
        result = render(scene, profile, Strategy.parse(strategy), 64, 0, threads=THREADS)
        runs.append(render_figures(result, time.process_time() - start))

    benchmark(timed)
    figures = min(runs, key=lambda f: f["cpu_seconds"])  # the round least disturbed by other work
    benchmark.extra_info.update({k: figures[k] for k in ("samples", "samples_per_s", "ray_time_share",
                                                         "outside_embree_us_per_sample")})
    assert 0 < figures["ray_time_share"] < 1


def _recorded_rays(scene, profile, samples: int):
    """Every Embree call (scene, origins, directions, tfar, occluded) of `samples` samples of the
    default strategy on the scene's seen pixels, recorded as `sample_values` makes them."""
    points, normals, mask, ctx = shading_points(scene, profile)
    P = np.resize(points[mask], (samples, 3))
    frames = shading_frames(np.resize(normals[mask], (samples, 3)))
    calls, run = [], embree_scene._run
    embree_scene._run = lambda *args: calls.append(args) or run(*args)
    try:
        batch = sample_values(ctx, DEFAULT, P, frames, rng_for(0, "rays"))
    finally:
        embree_scene._run = run
    return calls, batch


def test_ray_only_bound(benchmark, corner):
    """Issue 15's `ray_only_bound_samples_per_s`: the Embree calls of 8192 samples replayed alone
    (one thread), so the samples/s the rays by themselves allow; `bench` gets the same figure from a
    render's CPU time inside those calls."""
    calls, batch = _recorded_rays(*corner, 8192)
    benchmark(lambda: [embree_scene._run(s, o, d, t.copy() if isinstance(t, np.ndarray) else t, occ)
                       for s, o, d, t, occ in calls])
    rays = batch.probe_rays + batch.shadow_rays
    assert rays == sum(len(o) for _, o, _, _, _ in calls)
    if benchmark.stats is not None:  # None under --benchmark-disable
        seconds = benchmark.stats.stats.min
        benchmark.extra_info.update(rays=rays, ray_only_bound_samples_per_s=8192 / seconds,
                                    mrays_per_s=rays / seconds / 1e6)


@pytest.mark.parametrize("lobe", ["mis", "single"])
def test_weight_mis_against_single_lobe_on_skin(benchmark, lobe):
    """(e) the two renders whose time ratio is `weight_mis_time_ratio` (group `skin`)."""
    benchmark.group = "skin"
    scene, profile = _crop("sphere", 32), parse_profile("skin")
    result = benchmark(lambda: render(scene, profile, Strategy("mis-uniform", lobe, "all"), 16, 0, threads=THREADS))
    benchmark.extra_info.update(samples_per_s=int(result.mask.sum()) * 16 / result.seconds)


def test_reference_render_speed(benchmark):
    """(f) the reference on the same render as `test_samples_per_second[mis-uniform/mis/all]`."""
    scene, profile = _crop("corner", 32), parse_profile("gaussian:v=0.01")
    result = benchmark.pedantic(lambda: reference_render(scene, profile, Strategy(), 16, 0), rounds=1, iterations=1)
    benchmark.extra_info.update(samples_per_s=int(result.mask.sum()) * 16 / result.seconds)
    assert np.all(np.isfinite(result.mean))


def test_embreex_against_native_embree(benchmark, segments, tmp_path):
    """The bound on (a): embreex's `run` against a C loop of `rtcIntersect1` on the same library and rays."""
    import ctypes
    import shutil
    import subprocess
    from pathlib import Path

    import embreex

    gcc = shutil.which("gcc") or shutil.which("cc")
    libs = sorted((Path(embreex.__file__).parent.parent / "embreex.libs").glob("libembree4*.so*"))
    if gcc is None or not libs:
        pytest.skip("needs a C compiler and embreex's bundled libembree4")
    lib_path = tmp_path / "libnative.so"
    subprocess.run([gcc, "-O2", "-shared", "-fPIC", str(Path(__file__).with_name("native_embree.c")), "-o",
                    str(lib_path), str(libs[0]), f"-Wl,-rpath,{libs[0].parent}"], check=True)
    native = ctypes.CDLL(str(lib_path))
    ctx, o, d, length = segments
    v = np.ascontiguousarray(ctx.mesh.vertices - ctx.object.origin, np.float32)
    f = np.ascontiguousarray(ctx.mesh.faces, np.uint32)
    native.build(v.ctypes.data_as(ctypes.c_void_p), len(v), f.ctypes.data_as(ctypes.c_void_p), len(f))
    o32 = np.ascontiguousarray(o - ctx.object.origin, np.float32)
    d32, t32 = np.ascontiguousarray(d, np.float32), length.astype(np.float32)
    t, prim = np.empty(len(o32), np.float32), np.empty(len(o32), np.int32)
    args = [a.ctypes.data_as(ctypes.c_void_p) for a in (o32, d32, t32)]
    outs = [a.ctypes.data_as(ctypes.c_void_p) for a in (t, prim)]
    benchmark(lambda: native.cast(*args, len(o32), *outs))
    start = time.perf_counter()
    embreex_prim = ctx.object.embree.run(o32, d32, dists=t32.copy(), output=1)["primID"]
    benchmark.extra_info.update(rays=len(o32), embreex_ns_per_ray=(time.perf_counter() - start) / len(o32) * 1e9)
    assert np.array_equal(prim, embreex_prim)
