"""Float64 ray-shape intersection against the analytic shapes of a scene.

Every object is convex, so a line crosses its surface at most twice (a half-space once):
`line_crossings` returns both crossings (entry, exit) with their outward
normals, which is exactly what a probe segment needs (SPEC §3 step 4).
"""

from __future__ import annotations

import numpy as np

from reference.analytic import require_analytic
from bssrdf_api.scene import Box, HalfSpace, Rectangle, Sphere


def line_crossings(obj, origins, directions):
    """Crossings of the lines ``o + t d`` with the surface of a convex object.

    Parameters
    ----------
    obj : Sphere, Box or HalfSpace
    origins, directions : ndarray, shape (N, 3)
        Unit directions.

    Returns
    -------
    t : ndarray, shape (N, 2)
        Line parameters of the two crossings (entry first), NaN where absent.
    normals : ndarray, shape (N, 2, 3)
        Outward unit normals at the crossings.
    """
    require_analytic(obj)
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    if isinstance(obj, Sphere):
        return _sphere(obj, o, d)
    if isinstance(obj, Box):
        return _box(obj, o, d)
    if isinstance(obj, HalfSpace):
        return _halfspace(obj, o, d)
    raise TypeError(f"unknown object {obj!r}")


def _sphere(s: Sphere, o, d):
    # |o + t d - c|^2 = R^2 with |d| = 1; the stable quadratic of pbrt-v4 §6.8.1.
    oc = o - s.center
    b = np.einsum("ij,ij->i", oc, d)
    f = oc - b[:, None] * d
    disc = s.radius**2 - np.einsum("ij,ij->i", f, f)
    hit = disc >= 0
    root = np.sqrt(np.where(hit, disc, 0.0))
    q = -b - np.copysign(root, b)
    c = np.einsum("ij,ij->i", oc, oc) - s.radius**2
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = q, np.where(q != 0, c / q, 0.0)
    t = np.sort(np.stack([t0, t1], axis=1), axis=1)
    t[~hit] = np.nan
    points = o[:, None, :] + t[..., None] * d[:, None, :]
    return t, (points - s.center) / s.radius


def _box(b: Box, o, d):
    # Slab method (Kay & Kajiya 1986); the slab that binds t gives the face.
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        ta, tb = (b.min - o) * inv, (b.max - o) * inv
    ta = np.where(d == 0, np.where((o >= b.min) & (o <= b.max), -np.inf, np.nan), ta)
    tb = np.where(d == 0, np.where((o >= b.min) & (o <= b.max), np.inf, np.nan), tb)
    t_lo, t_hi = np.minimum(ta, tb), np.maximum(ta, tb)
    t_near = np.max(t_lo, axis=1)
    t_far = np.min(t_hi, axis=1)
    ok = (t_near <= t_far) & np.isfinite(t_near) & np.isfinite(t_far)  # NaN (a missed slab) propagates
    rows = np.arange(len(o))
    near_axis, far_axis = np.argmax(t_lo, axis=1), np.argmin(t_hi, axis=1)
    normals = np.zeros((len(o), 2, 3))
    normals[rows, 0, near_axis] = -np.sign(d[rows, near_axis])
    normals[rows, 1, far_axis] = np.sign(d[rows, far_axis])
    t = np.stack([t_near, t_far], axis=1)
    t[~ok] = np.nan
    return t, normals


def _halfspace(h: HalfSpace, o, d):
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.where(d[:, 2] != 0, (h.center[2] - o[:, 2]) / d[:, 2], np.nan)
    t = np.stack([t0, np.full_like(t0, np.nan)], axis=1)
    normals = np.zeros((len(o), 2, 3))
    normals[:, :, 2] = 1.0
    return t, normals


def rectangle_hit(rect: Rectangle, origins, directions):
    """Line parameter t where ``o + t d`` crosses the rectangle, NaN where it misses."""
    c = rect.corners
    e1, e2 = c[1] - c[0], c[3] - c[0]
    n = np.cross(e1, e2)
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    denom = d @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((c[0] - o) @ n) / denom
        p = o + t[:, None] * d - c[0]
        u, v = p @ e1 / (e1 @ e1), p @ e2 / (e2 @ e2)
    inside = (denom != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    return np.where(inside, t, np.nan)
