"""Speed of the fast path (issue 3, item 5), one benchmark per figure of `bssrdf-bench bench`.

Small workloads, so that `make test` (``--benchmark-disable``: one round each)
stays quick; `make bench` times them for real. The figures that are ratios go
to ``extra_info``; no test asserts a time.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from impl_numpy.bench import embree_throughput, mitsuba_throughput, probe_segments
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.render import render as reference_render
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene, parse_scene

THREADS = os.cpu_count() or 1
MAIN = ("mis-uniform/mis/all", "mis-pbrt/single/uniform-one", "normal/mis/reservoir-4", "uniform-disk")


def _crop(name: str, pixels: int):
    data = json.loads(json.dumps(load_scene(name).canonical))
    data["camera"]["resolution"] = [pixels, pixels]
    return parse_scene(data, source=f"{name}@{pixels}")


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


@pytest.mark.parametrize("strategy", MAIN)
def test_samples_per_second(benchmark, strategy):
    """(c) and (d): a whole render per strategy; samples/s and the share of thread time inside Embree."""
    scene, profile = _crop("corner", 32), parse_profile("gaussian:v=0.01")
    result = benchmark(lambda: render(scene, profile, Strategy.parse(strategy), 16, 0, threads=THREADS))
    samples = int(result.mask.sum()) * 16
    benchmark.extra_info.update(samples=samples, samples_per_s=samples / result.seconds,
                                ray_time_share=result.extra["ray_cpu_seconds"] / result.extra["job_cpu_seconds"])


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
