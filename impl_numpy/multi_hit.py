"""Every crossing of a probe segment with the object, by re-casting (embreex has no tnear).

After a hit at x on a face with outward normal n, the ray is cast again from

    x + offset * sign(n . d) * n

- the hit's geometric normal, on the side the ray travels to. Moving along
the ray direction instead leaves a ray that starts on a tilted triangle on
either side of it, about half the time in front, and it re-hits the same
triangle. Moving along the normal puts the origin a fixed distance behind
the face's plane as seen along the ray, so that face cannot be hit again.

A ray through a shared edge or vertex is reported once by Embree's
watertight test, but after the re-cast a neighbour face meeting at 90° (a
box edge) may still be found at the same point: a hit within a few offsets
of the previous crossing of the same ray is the same crossing, and is
dropped (real crossings that close only happen on features thinner than the
offset, tens of float32 ulps).

Embree's test is not watertight everywhere: a ray exactly through a vertex
can slip between the triangles around it (seen with directions whose
components are all equal). A closed surface is crossed an even number of
times between two points outside it (odd between inside and outside), so a
segment whose count has the wrong parity is cast again, moved sideways by a
few offsets (a measure-zero change of the sample).

The closed meshes of the analytic shapes bound a convex solid (a sphere's geodesic mesh, a
box), which a line crosses at most twice: once between an end inside and an
end outside, never between two ends inside, zero or two times between two
ends outside. Where both ends are certainly on their side (`CERTAIN_OFFSETS`
from the surface, far above float32 rounding), a segment stops being cast once
it has that many crossings, entering and leaving in turn, and one with both
ends inside is not cast at all: the casts skipped are the final misses, which
find nothing. A crossing the wrong way round (a spurious hit) turns the rule
off for its segment, which is then cast until it misses and parity-checked.

The rule also vouches for parity: a segment that ends with an even count of
its crossings left (none, or both of an outside pair) has the right parity,
so only those done with an odd count left, or with the rule off, go to the
parity check.

A mesh object (`bssrdf_api.mesh.MeshObject`) need not be convex (a fold is crossed again and
again): the convexity rule is off for it (`Mesh.convex`), every segment is cast until it misses,
and with no cheap inside test for its ends the parity check becomes an orientation check: along any
line the crossings of a closed, outward-oriented surface alternate, entering and leaving, so two
crossings in a row the same way round mean one was missed between them (or found twice), and the
segment is cast again, moved sideways. (A crossing missed before the first or after the last one
leaves the alternation intact and is not caught: a measure-zero event, as a slip is.)

Between two Embree calls the crossings are recorded and the live rays moved
on by one compiled loop (numba, `_advance`); the parity check is another.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit

from bssrdf_api.scene import Sphere
from impl_numpy.embree_scene import CERTAIN_OFFSETS, RayScene, intersect

MAX_ROUNDS = 64  # far above the crossings of any scene's segment; reaching it is a bug
DUPLICATE_OFFSETS = 4.0
PARITY_RETRIES = 3
CHUNK = 1 << 15  # segments per thread when a pool is given
NUDGE_OFFSETS = 16.0
UNKNOWN = -1  # crossings left of a segment whose ends are not both certain: cast until it misses


@njit(cache=True, nogil=True, inline="always")
def _inside(x, y, z, kind, a, b, sure_gap):
    """Inside the solid (sphere: centre a, radius b[0]; box: corners a, b), and whether that is certain."""
    if kind == 0:
        dx, dy, dz = x - a[0], y - a[1], z - a[2]
        gap = np.sqrt(dx * dx + dy * dy + dz * dz) - b[0]
    else:
        gap = max(a[0] - x, x - b[0], a[1] - y, y - b[1], a[2] - z, z - b[2])
    return gap < 0, abs(gap) > sure_gap


@njit(cache=True, nogil=True, inline="always")
def _ends(origins, directions, lengths, i, kind, a, b, sure_gap):
    """`_inside` of the start and of the end of segment i: (in_start, sure_start, in_end, sure_end)."""
    x, y, z, t = origins[i, 0], origins[i, 1], origins[i, 2], lengths[i]
    # the far end first: passed as expressions to the inlined `_inside`, it ran 3-5x slower
    ex, ey, ez = x + t * directions[i, 0], y + t * directions[i, 1], z + t * directions[i, 2]
    in_a, sure_a = _inside(x, y, z, kind, a, b, sure_gap)
    in_b, sure_b = _inside(ex, ey, ez, kind, a, b, sure_gap)
    return in_a, sure_a, in_b, sure_b


@njit(cache=True, nogil=True)
def _parity_kernel(origins, directions, lengths, ray, suspects, kind, a, b, sure_gap):
    """The `suspects` whose crossing count (their entries in the sorted `ray`) disagrees with the
    inside/outside state of their ends."""
    bad = np.zeros(len(suspects), np.bool_)
    for k in range(len(suspects)):
        i = suspects[k]
        count = np.searchsorted(ray, i, side="right") - np.searchsorted(ray, i, side="left")
        in_a, sure_a, in_b, sure_b = _ends(origins, directions, lengths, i, kind, a, b, sure_gap)
        bad[k] = sure_a and sure_b and ((count % 2 == 1) != (in_a != in_b))
    return suspects[bad]


@njit(cache=True, nogil=True, inline="always")
def _crossings(origins, directions, lengths, i, kind, a, b, sure_gap):
    """Crossings of segment i with a convex closed surface: 1 (one end inside), 0 (both inside), at most 2
    (both outside), or `UNKNOWN` (an end within `sure_gap` of it); and whether the first one enters the
    solid."""
    in_a, sure_a, in_b, sure_b = _ends(origins, directions, lengths, i, kind, a, b, sure_gap)
    if not (sure_a and sure_b):
        return UNKNOWN, not in_a
    if in_a != in_b:
        return 1, not in_a
    return (0 if in_a else 2), not in_a


@lru_cache(maxsize=8)
def _solid(mesh):
    """The solid of a closed mesh as `_inside` takes it (float64, read-only), and the gap within which its
    side is uncertain (remembered per mesh: asked twice per batch)."""
    solid = mesh.solid
    if isinstance(solid, Sphere):
        kind, a, b, gap = 0, solid.center, [solid.radius], 2.0 * mesh.chord_error + 1e-12 * solid.radius
    else:
        kind, a, b, gap = 1, solid.min, solid.max, 1e-12 * solid.size
    a, b = np.array(a, dtype=np.float64), np.array(b, dtype=np.float64)
    a.flags.writeable = b.flags.writeable = False
    return kind, a, b, float(gap)


def _wrong_parity(mesh, origins, directions, lengths, ray, suspects) -> np.ndarray:
    """The suspects (sorted segment indices) whose count of crossings in `ray` (sorted) has the wrong
    parity for `Mesh.contains` of their two ends, as one loop."""
    return _parity_kernel(origins, directions, lengths, ray, suspects, *_solid(mesh))


def _not_alternating(hits, directions, suspects) -> np.ndarray:
    """The suspects (sorted segment indices) with two crossings in a row the same way round (entering
    twice or leaving twice), impossible on a closed outward mesh: the parity check of a mesh object."""
    entering = np.einsum("ij,ij->i", hits.normals, directions[hits.ray]) < 0
    twice = (hits.ray[1:] == hits.ray[:-1]) & (entering[1:] == entering[:-1])
    bad = np.unique(hits.ray[1:][twice])
    return bad[np.isin(bad, suspects, assume_unique=True)]


def _suspects_at_fault(mesh, origins, directions, lengths, hits, suspects) -> np.ndarray:
    """The suspects whose crossings cannot be right: the wrong parity for their ends (a convex solid),
    or crossings that do not alternate (a mesh object)."""
    if mesh.convex:
        return _wrong_parity(mesh, origins, directions, lengths, hits.ray, suspects)
    return _not_alternating(hits, directions, suspects)


def _convex_solid(scene: RayScene):
    """`_solid` of the scene's closed mesh with the convexity rule's gap (module docstring); kind -1: no
    closed convex mesh, every segment cast until it misses."""
    if scene.closed is None or not scene.closed.convex:
        return -1, np.zeros(3), np.zeros(3), 0.0
    kind, a, b, sure_gap = _solid(scene.closed)
    return kind, a, b, max(sure_gap, CERTAIN_OFFSETS * scene.offset)


class Crossings(NamedTuple):
    """The crossings of a batch of probe segments with a scene (`probe_hits`)."""

    ray: np.ndarray      # (h,) int64: the segment of every crossing, in increasing order
    points: np.ndarray   # (h, 3) float64: crossing points, world coordinates, in order along each segment
    prim: np.ndarray     # (h,) int32: the face crossed (into `RayScene.normals`)
    normals: np.ndarray  # (h, 3) float64: its outward unit normal, `RayScene.normals[prim]`
    casts: int           # rays cast, re-casts included


def _sideways(directions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=directions.shape)
    v -= np.einsum("ij,ij->i", v, directions)[:, None] * directions
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def probe_hits(scene: RayScene, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray, pool=None):
    """Cross every segment ``origins + t * directions``, ``t in [0, lengths]``, with the scene.

    Parameters
    ----------
    scene : RayScene
        Object-only scene (occluders are not part of the surface).
    origins, directions : ndarray, (n, 3)
        Segment starts (world, float64) and unit directions.
    lengths : ndarray, (n,)
        Segment lengths.
    pool : ThreadPoolExecutor, optional
        Splits the segments into chunks, each crossed on its own thread.

    Returns
    -------
    Crossings
        Every crossing, grouped by segment in increasing order, in order along each segment.
    """
    if pool is not None and len(origins) > CHUNK:
        starts = range(0, len(origins), CHUNK)
        parts = list(pool.map(lambda i: probe_hits(scene, origins[i:i + CHUNK], directions[i:i + CHUNK],
                                                   lengths[i:i + CHUNK]), starts))
        return Crossings(np.concatenate([p.ray + i for p, i in zip(parts, starts)]),
                         *(np.concatenate([p[k] for p in parts]) for k in (1, 2, 3)), sum(p.casts for p in parts))
    origins, directions, lengths = (np.ascontiguousarray(a, dtype=np.float64) for a in (origins, directions, lengths))
    hits, suspects = _cross(scene, origins, directions, lengths)
    if scene.closed is None:
        return hits
    rng = None
    for _ in range(PARITY_RETRIES):
        bad = _suspects_at_fault(scene.closed, origins, directions, lengths, hits, suspects)
        if bad.size == 0:
            break
        rng = rng or np.random.default_rng(len(origins))  # deterministic nudges (made only when needed)
        nudged = origins[bad] + NUDGE_OFFSETS * scene.offset * _sideways(directions[bad], rng)
        again, s2 = _cross(scene, nudged, directions[bad], lengths[bad])
        suspects = bad[s2]
        keep = ~np.isin(hits.ray, bad)
        ray = np.concatenate([hits.ray[keep], bad[again.ray]])
        order = np.argsort(ray, kind="stable")
        hits = Crossings(ray[order], *(np.concatenate([a[keep], b])[order] for a, b in zip(hits[1:4], again[1:4])),
                         hits.casts + again.casts)
        origins = origins.copy()
        origins[bad] = nudged
    return hits


@njit(cache=True, nogil=True)
def _begin(origins, directions, lengths, local, kind, a, b, sure_gap):
    """The float32 rays Embree sees (about the local origin) of the segments that can cross the surface,
    their ends in float64 from those values, the segments' indices and their `_crossings` (kind -1:
    `UNKNOWN` for all), and whether the next crossing of each enters the solid."""
    counts, enters = np.full(len(origins), UNKNOWN, np.int64), np.zeros(len(origins), np.bool_)
    n = 0
    for i in range(len(origins)):
        if kind >= 0:
            counts[i], enters[i] = _crossings(origins, directions, lengths, i, kind, a, b, sure_gap)
        n += counts[i] != 0
    o32, d32 = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
    end, previous, tfar = np.empty((n, 3)), np.full((n, 3), np.nan), np.empty(n, np.float32)
    ids, left, entering = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.bool_)
    m = 0
    for i in range(len(origins)):
        if counts[i] == 0:
            continue
        for j in range(3):
            o32[m, j] = origins[i, j] - local[j]
            d32[m, j] = directions[i, j]
        for j in range(3):
            end[m, j] = np.float64(o32[m, j]) + lengths[i] * np.float64(d32[m, j])
        tfar[m], ids[m], left[m], entering[m] = lengths[i], i, counts[i], enters[i]
        m += 1
    return o32, d32, end, previous, tfar, ids, left, entering


@njit(cache=True, nogil=True)
def _face_normals(prim, normals):
    """The normals of the hit faces (rows of misses left unset), gathered in a loop of their own: the
    faces a batch hits are scattered over megabytes, and this short loop keeps many of their cache
    misses in flight at once, where inside `_advance`'s long body they ran one by one (`_advance` on
    the sphere's 297,680 faces, with this change and the scalars: 62-65 -> 24 ns per sample,
    docs/measured/stages-09670c8-c7b7555.txt)."""
    out = np.empty((len(prim), 3))
    for i in range(len(prim)):
        f = prim[i]
        if f >= 0:
            out[i, 0], out[i, 1], out[i, 2] = normals[f, 0], normals[f, 1], normals[f, 2]
    return out


@njit(cache=True, nogil=True)
def _advance(t, prim, live, normals, offset, duplicate2, found, h, suspects, q):
    """Record the crossings of one Embree pass and re-cast from the far side of each hit face.

    A hit within sqrt(duplicate2) of the ray's previous crossing is that crossing again
    (module docstring). A ray whose crossings `left` reach 0 is done; a fresh crossing that does
    not enter where the ray is `entering` (or leave where it is not) turns the rule off for that
    ray (`UNKNOWN`: cast until it misses, then the parity check). The fresh crossings (segment,
    local point, face, face normal) go to rows h... of `found`, the segments of the rays done with
    an odd count of crossings left (`UNKNOWN` included), the parity check's suspects, to rows q...
    of `suspects`, and the rays still short of their ends are compacted to the first rows of
    `live` (row m is written after row i >= m is read). Returns the rays still live, h and q.
    Nothing is allocated but the normals: a round's new arrays, boxed, then the rounds concatenated,
    were most of the drop in a 16-sample batch's cost on the sphere, 228-236 -> 194-207 us with
    the batch's copy since removed (`tools.stage_costs --samples 16`).
    Coordinates are scalars, not 3-arrays, which LLVM must assume alias the outputs.
    """
    o32, d32, end, previous, tfar, ids, left, entering = live
    hit_ray, hit_x, hit_prim, hit_n = found
    face_n = _face_normals(prim, normals)
    m = 0
    for i in range(len(t)):
        f = prim[i]
        if f < 0:
            if left[i] % 2 != 0:
                suspects[q] = ids[i]
                q += 1
            continue
        ti = np.float64(t[i])
        d0, d1, d2 = np.float64(d32[i, 0]), np.float64(d32[i, 1]), np.float64(d32[i, 2])
        n0, n1, n2 = face_n[i, 0], face_n[i, 1], face_n[i, 2]
        x0, x1, x2 = np.float64(o32[i, 0]) + ti * d0, np.float64(o32[i, 1]) + ti * d1, np.float64(o32[i, 2]) + ti * d2
        s0, s1, s2 = x0 - previous[i, 0], x1 - previous[i, 1], x2 - previous[i, 2]
        gap2 = s0 * s0 + s1 * s1 + s2 * s2  # products, not ** 2: numba's power cost ~6 ns per ray
        facing = n0 * d0 + n1 * d1 + n2 * d2
        remaining_crossings, enters, segment = left[i], entering[i], ids[i]
        if not gap2 < duplicate2:  # NaN (no previous crossing) is fresh
            hit_ray[h], hit_prim[h] = segment, f
            hit_x[h, 0], hit_x[h, 1], hit_x[h, 2] = x0, x1, x2
            hit_n[h, 0], hit_n[h, 1], hit_n[h, 2] = n0, n1, n2
            h += 1
            if remaining_crossings > 0:
                if (facing < 0) != enters:
                    remaining_crossings = UNKNOWN
                else:
                    remaining_crossings, enters = remaining_crossings - 1, not enters
                    if remaining_crossings == 0:
                        continue
        side = -offset if facing < 0 else offset
        m0, m1, m2 = np.float32(x0 + side * n0), np.float32(x1 + side * n1), np.float32(x2 + side * n2)
        e0, e1, e2 = end[i, 0], end[i, 1], end[i, 2]
        remaining = (e0 - np.float64(m0)) * d0 + (e1 - np.float64(m1)) * d1 + (e2 - np.float64(m2)) * d2
        if remaining > 0:
            o32[m, 0], o32[m, 1], o32[m, 2] = m0, m1, m2
            d32[m, 0], d32[m, 1], d32[m, 2] = d32[i, 0], d32[i, 1], d32[i, 2]
            end[m, 0], end[m, 1], end[m, 2] = e0, e1, e2
            previous[m, 0], previous[m, 1], previous[m, 2] = x0, x1, x2
            tfar[m], ids[m], left[m], entering[m] = remaining, segment, remaining_crossings, enters
            m += 1
        elif remaining_crossings % 2 != 0:
            suspects[q] = segment
            q += 1
    return m, h, q


@njit(cache=True, nogil=True)
def _by_segment(rays, points, prims, normals, n, origin):
    """The rounds' crossings grouped by segment (a stable counting sort: rounds are in order along each
    segment), points moved back to world coordinates (+ `origin`)."""
    count = np.zeros(n + 1, np.int64)
    for i in range(len(rays)):
        count[rays[i] + 1] += 1
    for i in range(n):
        count[i + 1] += count[i]
    order = np.empty(len(rays), np.int64)
    for i in range(len(rays)):
        order[count[rays[i]]] = i
        count[rays[i]] += 1
    world = np.empty((len(rays), 3))
    for k in range(len(rays)):
        i = order[k]
        world[k, 0] = points[i, 0] + origin[0]
        world[k, 1] = points[i, 1] + origin[1]
        world[k, 2] = points[i, 2] + origin[2]
    return rays[order], world, prims[order], normals[order]


def _room(found, need: int):
    """`found` (the crossing buffers), grown to at least `need` rows, the rows kept."""
    if len(found[0]) >= need:
        return found
    size = max(need, 2 * len(found[0]))
    return tuple(np.concatenate([a, np.empty((size - len(a),) + a.shape[1:], a.dtype)]) for a in found)


def _cross(scene: RayScene, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray):
    """One multi-hit pass: the `Crossings` of every segment, ordered by segment then distance, and the
    parity check's suspects (`_advance`), sorted."""
    n = len(origins)
    if n == 0:
        none = Crossings(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0, np.int32), np.zeros((0, 3)), 0)
        return none, np.zeros(0, np.int64)
    duplicate2 = (DUPLICATE_OFFSETS * scene.offset) ** 2
    live = _begin(origins, directions, lengths, scene.origin, *_convex_solid(scene))
    m = len(live[0])
    found = (np.empty(2 * m, np.int64), np.empty((2 * m, 3)), np.empty(2 * m, np.int32), np.empty((2 * m, 3)))
    suspects = np.empty(m, np.int64)  # a segment is done once
    casts = rounds = h = q = 0
    while m:
        if rounds == MAX_ROUNDS:
            raise RuntimeError(f"probe segments still crossing after {MAX_ROUNDS} re-casts")
        rounds, casts = rounds + 1, casts + m
        live = tuple(a[:m] for a in live)
        t, prim = intersect(scene, live[0], live[1], live[4])
        found = _room(found, h + m)
        m, h, q = _advance(t, prim, live, scene.normals, scene.offset, duplicate2, found, h, suspects, q)
    ray, points, prim, normals = _by_segment(*(a[:h] for a in found), n, scene.origin)
    return Crossings(ray, points, prim, normals, casts), np.sort(suspects[:q])
