"""The fast path's crossings on the built-in meshes against an independent brute-force ray/triangle
intersection (tests/brute_force.py): every crossing of every segment, in order.

Segments are random chords of each mesh's bounding box (the creased mesh's cross it up to 8
times) and probe-like segments about surface points (along the normal and tangents, 2 Rm long for
gaussian:v=0.01 and skin). A crossing agrees when the points are within float32 rounding of the
scene's extent off the brute force's face, and as far along the segment as a re-cast's offset
origin (64 ulps off the face left) moves it on a face met at that angle (the fast path finds them in
float32 about the local origin). The convexity rule
is off on every mesh object: a mesh declared convex (a bounding sphere as its solid) loses
crossings, which is why the rule must not apply.
"""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.scene import Sphere, load_scene
from impl_numpy import multi_hit
from impl_numpy.context import cached_context
from impl_numpy.embree_scene import build_ray_scene
from impl_numpy.multi_hit import probe_hits
from impl_numpy.tessellation import Mesh
from reference.profile import parse_profile
from tests.brute_force import chords, probe_like, segment_crossings

MESH_SCENES = ("fin", "crease", "pleat", "bumpy", "bumpy-1m")
SEGMENTS = {"fin": 300, "crease": 300, "pleat": 300, "bumpy": 300, "bumpy-1m": 100}
RM = {"gaussian:v=0.01": 0.3525, "skin": 9.61}


def _fast(ctx, origins, directions, lengths):
    hits = probe_hits(ctx.object, origins, directions, lengths)
    return hits.ray, hits.points


def _compare(obj, ctx, origins, directions, lengths):
    """Assert the fast path's crossings are the brute force's, segment by segment, in order; return
    the crossing counts."""
    ray, points = _fast(ctx, origins, directions, lengths)
    tol = 64 * float(np.spacing(np.float32(obj.size)))
    counts = []
    for i in range(len(origins)):
        t, faces = segment_crossings(obj.vertices, obj.faces, origins[i], directions[i], lengths[i])
        expected = origins[i] + t[:, None] * directions[i]
        got = points[ray == i]
        assert len(got) == len(expected), (i, len(got), len(expected))
        n = obj.normals[faces]
        off_face = np.abs(np.einsum("ij,ij->i", got - obj.vertices[obj.faces[faces, 0]], n))
        cos = np.abs(n @ directions[i])
        assert np.all(off_face < tol), i
        assert np.all(np.linalg.norm(got - expected, axis=1) < 4 * tol / np.maximum(cos, 1e-3)), i
        counts.append(len(t))
    return np.array(counts)


@pytest.mark.parametrize("name", MESH_SCENES)
def test_every_crossing_in_order_matches_brute_force(name):
    scene = load_scene(name)
    obj = scene.object
    ctx = cached_context(scene, parse_profile("gaussian:v=0.01"), np.zeros(3), np.zeros(3))
    rng = np.random.default_rng(29)
    n = SEGMENTS[name]
    counts = _compare(obj, ctx, *chords(obj.vertices, n, rng))
    for rm in RM.values():
        _compare(obj, ctx, *probe_like(obj.vertices, obj.faces, obj.normals, n, rm, rng))
    if name == "crease":
        assert counts.max() > 4  # nested crossings: folds crossed again and again


def test_the_crease_gives_probes_more_than_four_hits():
    """Probe-sized segments (2 Rm of gaussian:v=0.01 along a tangent) cross the creased mesh's folds
    more than four times."""
    obj = load_scene("crease").object
    ctx = cached_context(load_scene("crease"), parse_profile("gaussian:v=0.01"), np.zeros(3), np.zeros(3))
    rng = np.random.default_rng(4)
    counts = _compare(obj, ctx, *probe_like(obj.vertices, obj.faces, obj.normals, 1000, RM["gaussian:v=0.01"], rng))
    assert counts.max() > 4 and np.mean(counts > 2) > 0.01


def test_the_convexity_rule_is_off_for_mesh_objects_and_would_lose_crossings():
    """A mesh object's scene gives `_convex_solid` kind -1 (every segment cast until it misses); the same
    triangles declared convex (their bounding sphere as the solid) stop at two crossings and lose the
    folds' others against the brute force."""
    scene = load_scene("crease")
    obj = scene.object
    ctx = cached_context(scene, parse_profile("gaussian:v=0.01"), np.zeros(3), np.zeros(3))
    assert multi_hit._convex_solid(ctx.object)[0] == -1 and not ctx.mesh.convex
    origins, directions, lengths = chords(obj.vertices, 200, np.random.default_rng(7))
    counts = _compare(obj, ctx, origins, directions, lengths)
    assert counts.max() > 2
    mesh = ctx.mesh
    bounding = Sphere(obj.center, 0.5 * float(np.linalg.norm(obj.vertices.max(0) - obj.vertices.min(0))) * 1.01)
    wrong = build_ray_scene([Mesh(mesh.vertices, mesh.faces, mesh.normals, 0.0, bounding)], ctx.object.origin)
    ray = probe_hits(wrong, origins, directions, lengths).ray
    assert np.bincount(ray, minlength=len(origins)).max() <= 2 < counts.max()
