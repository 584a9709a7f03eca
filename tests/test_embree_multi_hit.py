"""Multi-hit probe segments through real Embree scenes: exact crossing counts (impl_numpy/multi_hit.py).

Every test here is deterministic: a convex closed mesh is crossed exactly
twice by any line through its interior, so each segment's count of
crossings is known without tolerance. The tests aim rays where re-casting
goes wrong: exactly through shared edges and vertices (missed or duplicated
hits), at grazing angles (self-hits of the triangle just left), and over
many random lines (missed hits anywhere). They test the re-casts themselves,
with the convexity rule that stops a segment at its last possible crossing
switched off (it would hide an extra hit); the last two hold that rule to
skipping only casts that find nothing, and to sending every segment a slip
left with the wrong parity to the parity check.
"""

from __future__ import annotations

import numpy as np
import pytest

from impl_numpy import multi_hit
from impl_numpy.embree_scene import build_ray_scene
from impl_numpy.multi_hit import probe_hits
from impl_numpy.probes import orthonormal_basis
from impl_numpy.tessellation import box_mesh, geodesic_sphere_mesh, sphere_mesh
from bssrdf_api.scene import Sphere

CENTRE = np.array([0.3, -0.2, 0.1])


def _every_cast(scene):
    """`multi_hit._convex_solid` without the convexity rule: every segment cast until it misses."""
    return -1, np.zeros(3), np.zeros(3), 0.0


@pytest.fixture(autouse=True)
def recast_until_a_miss(request, monkeypatch):
    if "convexity_rule" not in request.node.name:
        monkeypatch.setattr(multi_hit, "_convex_solid", _every_cast)


def _box():
    return box_mesh(CENTRE - 0.5, CENTRE + np.array([0.5, 0.5, 0.25]))


def _sphere():
    return geodesic_sphere_mesh(Sphere(CENTRE, 1.0), 6)


def _crossings(mesh, through, direction, reach=4.0):
    """Crossing counts of segments through the points `through` along `direction` (both ways, length 2 reach)."""
    scene = build_ray_scene([mesh], CENTRE)
    direction = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    ray, points, *_ = probe_hits(scene, through - reach * direction, direction, np.full(len(through), 2 * reach))
    return np.bincount(ray, minlength=len(through)), ray, points


def _interior_edges_and_vertices(mesh):
    e = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
    edges = np.unique(e, axis=0)
    v = mesh.vertices
    return np.concatenate([0.5 * (v[edges[:, 0]] + v[edges[:, 1]]), 0.3 * v[edges[:, 0]] + 0.7 * v[edges[:, 1]], v])


@pytest.mark.parametrize("make", [_box, _sphere], ids=["box", "sphere"])
def test_lines_through_shared_edges_and_vertices_cross_exactly_twice(make):
    """Lines through every edge point and vertex towards the centre: 2 crossings each, none missed or doubled."""
    mesh = make()
    points = _interior_edges_and_vertices(mesh)
    centre = mesh.vertices.mean(axis=0)
    counts, _, _ = _crossings(mesh, points, centre - points)
    assert np.all(counts == 2), f"counts {np.bincount(counts)} (index = crossings per line)"


@pytest.mark.parametrize("make", [_box, _sphere], ids=["box", "sphere"])
def test_axis_aligned_lines_through_edges_cross_exactly_twice(make):
    """Probe axes are often parallel to a box's faces and edges: lines along x, y, z through edge points."""
    mesh = make()
    points = _interior_edges_and_vertices(mesh)
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        inside = np.all((points[:, others] > lo[others] + 1e-3) & (points[:, others] < hi[others] - 1e-3), axis=1)
        if make is _sphere:
            inside &= np.linalg.norm((points - CENTRE)[:, others], axis=1) < 0.95
        direction = np.zeros((inside.sum(), 3))
        direction[:, axis] = 1.0
        counts, _, _ = _crossings(mesh, points[inside], direction)
        assert np.all(counts == 2), f"axis {axis}: counts {np.bincount(counts)}"


@pytest.mark.parametrize("make", [_box, _sphere], ids=["box", "sphere"])
def test_grazing_lines_have_no_self_hits(make):
    """Lines at 1e-1 ... 1e-5 rad to the surface: exactly 2 distinct crossings (a self-hit would add more)."""
    mesh = make()
    rng = np.random.default_rng(7)
    face = rng.integers(len(mesh.faces), size=4000)
    bary = rng.dirichlet(np.ones(3), size=face.size)
    points = np.einsum("ik,ikd->id", bary, mesh.vertices[mesh.faces[face]])
    n = mesh.normals[face]
    tangent = np.cross(n, rng.normal(size=(face.size, 3)))
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    angle = 10.0 ** rng.uniform(-5, -1, size=face.size)
    direction = np.cos(angle)[:, None] * tangent - np.sin(angle)[:, None] * n  # entering the solid
    counts, ray, hits = _crossings(mesh, points, direction)
    inside = counts > 0  # a grazing line may leave through a neighbour of a convex edge first: 0 or 2
    assert np.all(counts[inside] == 2), f"counts {np.bincount(counts)}"
    first = np.searchsorted(ray, np.nonzero(counts == 2)[0])  # hits are ordered by segment
    assert np.all(np.linalg.norm(hits[first + 1] - hits[first], axis=1) > 0)
    assert inside.mean() > 0.9


def test_random_lines_match_the_analytic_crossing_count():
    """200 000 random lines through a fine sphere mesh: 2 crossings inside the inradius, 0 outside the sphere."""
    mesh = sphere_mesh(Sphere(CENTRE, 1.0), 1e-4)
    rng = np.random.default_rng(3)
    direction = rng.normal(size=(200_000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    offset = rng.uniform(-1.2, 1.2, size=(200_000, 3))
    offset -= np.einsum("ij,ij->i", offset, direction)[:, None] * direction  # closest point of the line
    distance = np.linalg.norm(offset, axis=1)
    counts, _, _ = _crossings(mesh, CENTRE + offset, direction)
    assert np.all(counts[distance < 1.0 - 2 * mesh.chord_error] == 2)
    assert np.all(counts[distance > 1.0] == 0)


def test_segment_ends_are_respected():
    """Segments that stop short of a face do not see it; segments are [0, length]."""
    mesh = _box()  # z faces at CENTRE.z - 0.5 and CENTRE.z + 0.25
    scene = build_ray_scene([mesh], CENTRE)
    start = np.tile(CENTRE + [0.01, 0.02, -1.0], (3, 1))
    up = np.tile([0.0, 0.0, 1.0], (3, 1))
    ray = probe_hits(scene, start, up, np.array([0.45, 0.55, 1.3])).ray
    assert np.bincount(ray, minlength=3).tolist() == [0, 1, 2]


def test_nested_surfaces_give_every_crossing_in_order():
    """Lines through the innermost of three nested boxes cross six faces: all six found, in order along
    each line (more crossings than the first buffer holds: it grows)."""
    boxes = [box_mesh(CENTRE - s, CENTRE + s) for s in (0.2, 0.3, 0.4)]
    scene = build_ray_scene(boxes, CENTRE)
    rng = np.random.default_rng(3)
    through = CENTRE + rng.uniform(-0.15, 0.15, size=(5000, 3))
    direction = rng.normal(size=(5000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    start = through - 2.0 * direction
    hits = probe_hits(scene, start, direction, np.full(len(through), 4.0))
    assert np.all(np.bincount(hits.ray, minlength=len(through)) == 6)
    distance = np.einsum("ij,ij->i", hits.points - start[hits.ray], direction[hits.ray]).reshape(-1, 6)
    assert np.all(np.diff(distance, axis=1) > 0)


def _probe_chords(mesh, rng, n=60_000, rm=0.3):
    """Segments as the estimator draws them: chords of the sphere of radius `rm` around points of the
    faces, along the face's normal or a tangent, at a uniform disk point (ends inside, outside, near
    edges and corners)."""
    face = rng.integers(len(mesh.faces), size=n)
    bary = rng.dirichlet(np.ones(3), size=n)
    P = np.einsum("ik,ikd->id", bary, mesh.vertices[mesh.faces[face]])
    N = mesh.normals[face]
    T, B = orthonormal_basis(N)
    frame = np.stack([N, T, B], axis=1)
    axis = rng.integers(3, size=n)
    a, b, c = (frame[np.arange(n), (axis + k) % 3] for k in range(3))
    r, phi = rm * np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    h = np.sqrt(rm * rm - r * r)
    start = P + (r * np.cos(phi))[:, None] * b + (r * np.sin(phi))[:, None] * c - h[:, None] * a
    return start, a, 2 * h


def _grazing_lines(mesh, rng, n=4000):
    """Lines entering the solid at 1e-5 ... 1e-1 rad to a face, through points of it (as
    `test_grazing_lines_have_no_self_hits`), 4 units either side: both ends outside."""
    face = rng.integers(len(mesh.faces), size=n)
    points = np.einsum("ik,ikd->id", rng.dirichlet(np.ones(3), size=n), mesh.vertices[mesh.faces[face]])
    normal = mesh.normals[face]
    tangent = np.cross(normal, rng.normal(size=(n, 3)))
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    angle = 10.0 ** rng.uniform(-5, -1, size=n)
    direction = np.cos(angle)[:, None] * tangent - np.sin(angle)[:, None] * normal
    return points - 4.0 * direction, direction, np.full(n, 8.0)


def _edge_grazing_lines(mesh, rng, n=4000):
    """Lines through points of the mesh's edges, 1e-5 ... 1e-1 rad inwards off the line that touches the
    solid only there (across the edge) or off the edge itself, 4 units either side."""
    e = np.unique(np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]),
                          axis=1), axis=0)
    edges = e[rng.integers(len(e), size=n)]
    s = rng.random(n)[:, None]
    points = (1 - s) * mesh.vertices[edges[:, 0]] + s * mesh.vertices[edges[:, 1]]
    along = mesh.vertices[edges[:, 1]] - mesh.vertices[edges[:, 0]]
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    inward = mesh.vertices.mean(axis=0) - points
    inward -= np.einsum("ij,ij->i", inward, along)[:, None] * along
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    across = np.cross(along, inward)
    angle = 10.0 ** rng.uniform(-5, -1, size=n)
    direction = np.cos(angle)[:, None] * across + np.sin(angle)[:, None] * inward
    direction = np.where(rng.random(n)[:, None] < 0.5, direction, np.cos(angle)[:, None] * along
                         + np.sin(angle)[:, None] * inward)
    return points - 4.0 * direction, direction, np.full(n, 8.0)


@pytest.mark.parametrize("make", [_box, _sphere], ids=["box", "sphere"])
def test_the_convexity_rule_skips_only_casts_that_find_nothing(make, monkeypatch):
    """Probe chords, lines through every edge and vertex, lines grazing a face or an edge: the same
    crossings (segment, point, face, bit for bit) with the rule as without, with fewer casts in every
    set (the rule at work) and at least a quarter fewer on the chords. Each crossing's normal is its
    face's."""
    mesh = make()
    scene = build_ray_scene([mesh], CENTRE)
    rng = np.random.default_rng(11)
    points = _interior_edges_and_vertices(mesh)
    towards = mesh.vertices.mean(axis=0) - points
    towards /= np.linalg.norm(towards, axis=1, keepdims=True)
    sets = {"chords": _probe_chords(mesh, rng), "edges": (points - 4 * towards, towards, np.full(len(points), 8.0)),
            "grazing faces": _grazing_lines(mesh, rng), "grazing edges": _edge_grazing_lines(mesh, rng)}
    casts = {}
    for name, (origins, directions, lengths) in sets.items():
        with_rule = probe_hits(scene, origins, directions, lengths)
        with monkeypatch.context() as m:
            m.setattr(multi_hit, "_convex_solid", _every_cast)
            without = probe_hits(scene, origins, directions, lengths)
        for kept, every in zip(with_rule[:4], without[:4]):
            np.testing.assert_array_equal(kept, every, err_msg=name)
        np.testing.assert_array_equal(with_rule.normals, scene.normals[with_rule.prim], err_msg=name)
        casts[name] = with_rule.casts / without.casts
    assert casts["chords"] <= 0.75 and max(casts.values()) < 1, f"casts with the rule / without: {casts}"



def _slipping(intersect, slippery):
    """`intersect` that slips through the first surface on rays from the float32 origins `slippery` (a
    set of row bytes), as Embree through a vertex: the hit reported is the next one along the ray."""
    def slipped(scene, o32, d32, tfar, pool=None):
        t, prim = intersect(scene, o32, d32, tfar, pool)
        rows = np.nonzero([row.tobytes() in slippery for row in o32])[0]
        rows = rows[prim[rows] >= 0]
        skip = (t[rows] + np.float32(8 * scene.offset)).astype(np.float32)
        t2, p2 = intersect(scene, o32[rows] + skip[:, None] * d32[rows], d32[rows], tfar[rows] - skip)
        t, prim = t.copy(), prim.copy()
        t[rows], prim[rows] = np.where(p2 >= 0, skip + t2, t[rows]), p2
        return t, prim
    return slipped


def _wrong_parity_anywhere(scene, mesh, origins, directions, lengths, ray):
    """Segments (ends 64 offsets or more clear of the surface and of the mesh's chord error) whose crossing
    count has the wrong parity."""
    kind, a, b, gap = multi_hit._solid(mesh)
    return multi_hit._parity_kernel(origins, directions, lengths, ray, np.arange(len(origins)), kind, a, b,
                                    max(gap, 64 * scene.offset))


@pytest.mark.parametrize("make", [_box, _sphere], ids=["box", "sphere"])
def test_every_slipped_crossing_reaches_the_parity_check_under_the_convexity_rule(make, monkeypatch):
    """Embree slipping through the first surface of every fifth segment (probe chords; on the box also
    lines ending half an offset past the top face, whose end the rule cannot vouch for): with the rule,
    which parity-checks only the segments done with an odd count of crossings left, no segment keeps a
    wrong parity (and every re-cast crossing keeps its face's normal), where without the retries
    thousands do."""
    mesh = make()
    scene = build_ray_scene([mesh], CENTRE)
    origins, directions, lengths = _probe_chords(mesh, np.random.default_rng(5), n=20_000)
    if make is _box:
        xy = np.random.default_rng(6).uniform(-0.4, 0.4, size=(2000, 2)) + CENTRE[:2]
        top = CENTRE[2] + 0.25
        starts = np.column_stack([xy, np.full(len(xy), top - 1.0)])
        origins = np.concatenate([origins, starts])
        directions = np.concatenate([directions, np.tile([0.0, 0.0, 1.0], (len(xy), 1))])
        lengths = np.concatenate([lengths, np.full(len(xy), 1.0 + 0.5 * scene.offset)])
    o32 = np.ascontiguousarray(origins - scene.origin, dtype=np.float32)
    slippery = {row.tobytes() for row in o32[::5]}
    monkeypatch.setattr(multi_hit, "intersect", _slipping(multi_hit.intersect, slippery))
    hits = probe_hits(scene, origins, directions, lengths)
    ray = hits.ray
    np.testing.assert_array_equal(hits.normals, scene.normals[hits.prim])
    assert _wrong_parity_anywhere(scene, mesh, origins, directions, lengths, ray).size == 0
    assert np.all(np.bincount(ray, minlength=len(origins))[20_000:] == 2)  # the lines past the top face
    monkeypatch.setattr(multi_hit, "PARITY_RETRIES", 0)
    unmended = probe_hits(scene, origins, directions, lengths).ray
    assert _wrong_parity_anywhere(scene, mesh, origins, directions, lengths, unmended).size > 1000
