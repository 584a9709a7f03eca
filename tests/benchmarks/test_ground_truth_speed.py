"""Speed of the Mitsuba ground truth at a reduced size (issue 12, item 5).

Per commit `make bench` times: the plane as one repeated row (what the ground
truth renders) and in full, with the ratio of the two from one run in
``extra_info``; the sphere, whose cost follows its paths' vertices (about
1 / (1 - albedo) per path, docs/mitsuba.md). 16 x 16 pixels, 256 spp (64 for the sphere),
``sigma_t=20,albedo=0.99``, no cache. No test asserts a time.
"""

from __future__ import annotations

import time

import pytest

from bssrdf_api.scene import load_scene
from impl_mitsuba.ground_truth import render_passes
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.variant import choose_variant

PIXELS, SPP = 16, 256
MEDIUM = "sigma_t=20,albedo=0.99"


def _scene(name: str):
    return load_scene(name).with_resolution((PIXELS, PIXELS))


@pytest.fixture(scope="module")
def variant():
    chosen, _ = choose_variant()
    if chosen.startswith("scalar"):
        pytest.skip(f"{chosen}: the benchmark needs a JIT variant")
    return chosen


def test_plane_strip(benchmark, variant):
    """The plane as the ground truth renders it: one row, repeated; and the full image once, for the ratio."""
    scene, medium = _scene("plane"), parse_medium(MEDIUM)
    render_passes(scene, medium, 2, 0, variant)  # compiles the kernels outside the timed rounds
    result = benchmark.pedantic(lambda: render_passes(scene, medium, SPP, 0, variant), rounds=3, iterations=1)
    start = time.perf_counter()
    render_passes(scene, medium, SPP, 0, variant, strip="off")
    full = time.perf_counter() - start
    benchmark.extra_info.update(strip_seconds=result.seconds, full_seconds=full, full_over_strip=full / result.seconds)
    assert result.extra["strip"]["rows_sharing_samples"] == PIXELS


def test_sphere(benchmark, variant):
    """The sphere: every pixel traced."""
    scene, medium = _scene("sphere"), parse_medium(MEDIUM)
    render_passes(scene, medium, 2, 0, variant)
    result = benchmark.pedantic(lambda: render_passes(scene, medium, SPP // 4, 0, variant), rounds=3, iterations=1)
    benchmark.extra_info.update(samples_per_s=result.probe_rays / result.seconds)
    assert result.mask.any()
