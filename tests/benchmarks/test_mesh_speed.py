"""Speed of the fast path on mesh objects (issue 29): multi-hit probe casts on the bumpy ball at
1e4 and 1e6 triangles, the same probe segments on both (their shading points from the coarse one).

`make bench` times them; the casts per segment go to ``extra_info``. No test asserts a time; the
cost against triangle count over three decades is `python -m tools.mesh_cost` (docs/meshes.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.scene import load_scene, parse_scene
from impl_numpy.bench import probe_segments
from impl_numpy.context import cached_context
from impl_numpy.multi_hit import probe_hits
from reference.profile import parse_profile

PROFILE = parse_profile("gaussian:v=0.01")


def _bumpy(triangles: int):
    data = dict(load_scene("bumpy").canonical)
    data["object"] = dict(data["object"], triangles=triangles)
    return parse_scene(data).with_resolution((32, 32))


@pytest.fixture(scope="module")
def segments():
    _, origins, directions, lengths = probe_segments(_bumpy(10_000), PROFILE, 16, 0)
    return origins, directions, lengths


@pytest.mark.parametrize("triangles", [10_000, 1_000_000])
def test_probe_casts_on_a_mesh(benchmark, segments, triangles):
    scene = _bumpy(triangles)
    ctx = cached_context(scene, PROFILE, np.zeros(3), np.zeros(3))
    probe_hits(ctx.object, *(a[:1024] for a in segments))  # compiles the loop
    hits = benchmark(probe_hits, ctx.object, *segments)
    benchmark.extra_info.update(triangles=int(len(ctx.mesh.faces)), casts_per_segment=hits.casts / len(segments[0]))
    assert hits.casts >= len(segments[0]) and len(hits.ray) > 0
