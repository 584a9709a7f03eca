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
"""

from __future__ import annotations

import numpy as np

from impl_numpy.embree_scene import RayScene, intersect, to_local

MAX_ROUNDS = 64  # far above the crossings of any scene's segment; reaching it is a bug
DUPLICATE_OFFSETS = 4.0
PARITY_RETRIES = 3
CHUNK = 1 << 15  # segments per thread when a pool is given
NUDGE_OFFSETS = 16.0


def _wrong_parity(mesh, starts, ends, counts) -> np.ndarray:
    """Segments whose crossing count disagrees with the inside/outside state of their ends."""
    inside_a, sure_a = mesh.contains(starts)
    inside_b, sure_b = mesh.contains(ends)
    return sure_a & sure_b & ((counts % 2 == 1) != (inside_a != inside_b))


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
    ray : ndarray (h,) int
        The segment of every crossing, in increasing order.
    points : ndarray (h, 3) float64
        Crossing points, world coordinates, in order along each segment.
    prim : ndarray (h,) int
        Face index of every crossing (into ``scene.normals``).
    casts : int
        Rays cast, re-casts included.
    """
    if pool is not None and len(origins) > CHUNK:
        starts = range(0, len(origins), CHUNK)
        parts = list(pool.map(lambda i: probe_hits(scene, origins[i:i + CHUNK], directions[i:i + CHUNK],
                                                   lengths[i:i + CHUNK]), starts))
        return (np.concatenate([p[0] + i for p, i in zip(parts, starts)]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]), sum(p[3] for p in parts))
    ray, points, prim, casts = _cross(scene, origins, directions, lengths)
    if scene.closed is None:
        return ray, points, prim, casts
    origins = np.asarray(origins, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.float64)
    rng = np.random.default_rng(len(origins))  # deterministic nudges
    for _ in range(PARITY_RETRIES):
        counts = np.bincount(ray, minlength=len(origins))
        ends = origins + lengths[:, None] * directions
        bad = np.nonzero(_wrong_parity(scene.closed, origins, ends, counts))[0]
        if bad.size == 0:
            break
        nudged = origins[bad] + NUDGE_OFFSETS * scene.offset * _sideways(directions[bad], rng)
        r2, p2, f2, c2 = _cross(scene, nudged, directions[bad], lengths[bad])
        keep = ~np.isin(ray, bad)
        ray = np.concatenate([ray[keep], bad[r2]])
        points = np.concatenate([points[keep], p2])
        prim = np.concatenate([prim[keep], f2])
        order = np.argsort(ray, kind="stable")
        ray, points, prim, casts = ray[order], points[order], prim[order], casts + c2
        origins = origins.copy()
        origins[bad] = nudged
    return ray, points, prim, casts


def _cross(scene: RayScene, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray):
    """One multi-hit pass: the crossings of every segment, ordered by segment then distance."""
    if len(origins) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0, dtype=np.int32), 0
    # One row per live segment: origin, direction, end point, previous crossing
    # (local float64 copies of the float32 values Embree sees), filtered at once.
    state = np.empty((len(origins), 12))
    state[:, 0:3] = to_local(scene, origins)
    state[:, 3:6] = np.asarray(directions, dtype=np.float32)
    state[:, 6:9] = state[:, 0:3] + np.asarray(lengths, dtype=np.float64)[:, None] * state[:, 3:6]
    state[:, 9:12] = np.nan
    ids = np.arange(len(origins))
    tfar = np.asarray(lengths, dtype=np.float32)
    rays, points, prims, casts = [], [], [], 0
    for _ in range(MAX_ROUNDS):
        casts += ids.size
        t, prim = intersect(scene, state[:, 0:3].astype(np.float32), state[:, 3:6].astype(np.float32), tfar)
        hit = prim >= 0
        ids, prim, t, state = ids[hit], prim[hit], t[hit], state[hit]
        o, d, end, previous = state[:, 0:3], state[:, 3:6], state[:, 6:9], state[:, 9:12]
        x = o + t[:, None] * d
        gap = x - previous
        fresh = ~(np.einsum("ij,ij->i", gap, gap) < (DUPLICATE_OFFSETS * scene.offset) ** 2)
        rays.append(ids[fresh])
        points.append(x[fresh])
        prims.append(prim[fresh])
        normal = scene.normals[prim]
        side = np.where(np.einsum("ij,ij->i", normal, d) < 0, -scene.offset, scene.offset)
        state[:, 0:3] = (x + side[:, None] * normal).astype(np.float32)
        state[:, 9:12] = x
        remaining = np.einsum("ij,ij->i", end - state[:, 0:3], d)
        go = remaining > 0
        if not np.any(go):
            break
        ids, state, tfar = ids[go], state[go], remaining[go].astype(np.float32)
    else:
        raise RuntimeError(f"probe segments still crossing after {MAX_ROUNDS} re-casts")
    ray, pts, prim = np.concatenate(rays), np.concatenate(points) + scene.origin, np.concatenate(prims)
    order = np.argsort(ray, kind="stable")  # rounds are in order along each segment
    return ray[order], pts[order], prim[order], casts
