"""The calibration workload: fixed work timed in every benchmark session, to divide the others by.

Two kernels that depend on numpy and embreex only, never on this project's
code, spread over every core like the fast path: a numpy kernel (exp, sort,
sum on 2^20 float64 per thread) and an Embree batch (2^17 closest-hit rays per
thread into a fixed 20 000-triangle sphere). A session's calibration time is
the geometric mean of their medians (`reports.perf_history.calibration_time`);
a benchmark's median over it is a ratio measured in one session, from which the
machine's load of that session cancels. The slowdown switch never touches them.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

THREADS = os.cpu_count() or 1
NUMPY_N = 1 << 20
RAYS = 1 << 17


def numpy_kernel(chunks, pool):
    return sum(pool.map(lambda x: float(np.sort(np.exp(x) * x).sum()), chunks))


def sphere_mesh(n: int = 100):
    """A UV sphere of radius 1: ``2 n (n - 1)`` triangles, float32 vertices and int32 faces."""
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n + 1), np.linspace(0, 2 * np.pi, n + 1), indexing="ij")
    v = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = i * (n + 1) + j, i * (n + 1) + j + 1
    c, d = a + n + 1, b + n + 1
    faces = np.concatenate([np.stack([a, c, b], -1)[1:], np.stack([b, c, d], -1)[:-1]]).reshape(-1, 3)
    return v.astype(np.float32), faces.astype(np.int32)


def embree_batch(scene, rays, pool):
    return sum(pool.map(lambda r: int((scene.run(*r, output=1)["primID"] >= 0).sum()), rays))


@pytest.fixture(scope="module")
def pool():
    with ThreadPoolExecutor(THREADS) as p:
        yield p


def test_calibration_numpy(benchmark, pool):
    rng = np.random.default_rng(0)
    chunks = [rng.random(NUMPY_N) for _ in range(THREADS)]
    assert benchmark(numpy_kernel, chunks, pool) > 0


def test_calibration_embree(benchmark, pool):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, *sphere_mesh())
    rng = np.random.default_rng(0)
    rays = []
    for _ in range(THREADS):
        origins = np.ascontiguousarray(rng.uniform(-0.5, 0.5, (RAYS, 3)) + [0, 0, -3], np.float32)
        dirs = np.ascontiguousarray(np.tile([0, 0, 1], (RAYS, 1)), np.float32)
        rays.append((origins, dirs, np.full(RAYS, 10.0, np.float32)))
    assert benchmark(embree_batch, scene, rays, pool) == RAYS * THREADS  # every ray aims inside the sphere
