"""An independent ray/triangle intersection in float64 numpy (Moller & Trumbore 1997), every triangle
against every segment, for checking the fast path's multi-hit crossings on meshes."""

from __future__ import annotations

import numpy as np


def segment_crossings(vertices, faces, origin, direction, length):
    """Every crossing of the segment ``origin + t direction``, ``0 < t <= length``, with the triangles:
    (t sorted, faces), both in order along the segment."""
    centre, radius = _bounds(vertices, faces)
    offset = centre - origin
    along = offset @ direction
    gap2 = np.einsum("ij,ij->i", offset, offset) - along**2  # squared distance of each centre from the line
    near = np.nonzero((gap2 <= radius**2) & (along >= -radius) & (along <= length + radius))[0]
    tri = vertices[faces[near]]
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / det
        s = origin - v0
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ direction) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t <= length)
    order = np.argsort(t[hit])
    return t[hit][order], near[hit][order]


_BOUNDS: dict = {}


def _bounds(vertices, faces):
    """Each triangle's centroid and the radius of the ball about it that holds the triangle (remembered)."""
    key = (id(vertices), id(faces))
    if key not in _BOUNDS:
        tri = vertices[faces]
        centre = tri.mean(axis=1)
        _BOUNDS[key] = centre, np.linalg.norm(tri - centre[:, None], axis=2).max(axis=1) * (1 + 1e-9) + 1e-12
    return _BOUNDS[key]


def chords(vertices, count: int, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random segments right through the mesh's bounding box (grown by 10%): origins, unit
    directions, lengths."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre, reach = 0.5 * (lo + hi), 0.55 * float(np.linalg.norm(hi - lo))
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    through = lo + rng.random((count, 3)) * (hi - lo)
    offset = through - centre
    through -= np.einsum("ij,ij->i", offset, d)[:, None] * d  # the chord's point nearest the centre
    return through - reach * d, d, np.full(count, 2.0 * reach)


def probe_like(vertices, faces, normals, count: int, reach: float, rng):
    """Segments like probes: through a random surface point's neighbourhood, along its normal or a
    tangent, ``2 reach`` long, centred on a point up to `reach` off the surface point in its plane."""
    f = rng.integers(len(faces), size=count)
    w = rng.dirichlet(np.ones(3), size=count)
    P = np.einsum("ik,ikd->id", w, vertices[faces[f]])
    n = normals[f]
    t = np.cross(n, rng.normal(size=(count, 3)))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    axis = rng.integers(3, size=count)
    a = np.where((axis == 0)[:, None], n, np.where((axis == 1)[:, None], t, b))
    u = np.where((axis == 0)[:, None], t, n)
    D = P + reach * rng.random(count)[:, None] * u
    return D - reach * a, a, np.full(count, 2.0 * reach)
