"""Points spread evenly over a triangle mesh: stratified along a Morton curve, area-weighted.

The mesh is first cut into small triangles: every face whose longest edge exceeds `SPLIT` × spacing
is halved at that edge's midpoint, again and again (longest-edge bisection keeps the pieces' angles
bounded, Rosenberg and Stenger 1975), so that no piece is much wider than the spacing. The pieces,
ordered along a Morton (Z-order) curve of their centroids, are laid end to end by area on [0, A),
and ``N = round(A / spacing²)`` points take one stratum ``[i A/N, (i + 1) A/N)`` each, at a uniform
position in it: the point lies in the piece its position falls in, at
``(1 - √t) c0 + √t (1 - ξ) c1 + √t ξ c2`` with ``t`` the share of that piece's area it has run
through and ``ξ`` uniform (an area-preserving map of the unit square onto a triangle: Shirley and
Chiu; pbrt-v4 ``SampleUniformTriangle``). Each point stands for ``A_i = A / N``. Every surface point
lies in exactly one stratum, where its density is N / A: the sum ``Σ f(x_i) A_i`` is an unbiased
estimate of ``∫ f dA`` for every seed's point set, as on the analytic shapes
(`impl_pointcloud.stratify`). The curve is local, so a stratum is a compact patch about a spacing
across (a few pieces, or part of one) and its error falls with the spacing (docs/point-clouds.md).
At fine spacings there are 1.7-2 pieces per point (72 bytes each, freed before the irradiance);
at coarse ones the faces themselves.
"""

from __future__ import annotations

import numpy as np

from impl_pointcloud.surface import triangle_areas

SPLIT = 2.0      # pieces are halved until their longest edge is at most SPLIT x spacing
MORTON_BITS = 21  # per axis: 63-bit codes


def mesh_count(area: float, spacing: float) -> int:
    """How many points `stratify_mesh` puts on a mesh of total `area` at `spacing`."""
    return max(1, round(area / spacing**2))


def _bisect(corners: np.ndarray, face: np.ndarray, longest: float):
    """Halve each triangle (k, 3, 3) whose longest edge exceeds `longest` at that edge's midpoint, until
    none does; their faces (k,) follow them."""
    done_c, done_f = [], []
    while len(corners):
        edge = np.stack([np.linalg.norm(corners[:, (i + 1) % 3] - corners[:, i], axis=1) for i in range(3)], axis=1)
        split = edge.max(axis=1) > longest
        done_c.append(corners[~split])
        done_f.append(face[~split])
        c, f, e = corners[split], face[split], np.argmax(edge[split], axis=1)
        rows = np.arange(len(c))
        a, b, o = c[rows, e], c[rows, (e + 1) % 3], c[rows, (e + 2) % 3]  # edge a-b, opposite corner o
        m = 0.5 * (a + b)
        corners = np.concatenate([np.stack([a, m, o], axis=1), np.stack([m, b, o], axis=1)])
        face = np.concatenate([f, f])
    return np.concatenate(done_c), np.concatenate(done_f)


def _spread(x: np.ndarray) -> np.ndarray:
    """The low 21 bits of each uint64 spread to every third bit (the Morton interleave)."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def morton_order(points: np.ndarray) -> np.ndarray:
    """The order of `points` (n, 3) along a Morton curve over their bounding box."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = (2**MORTON_BITS - 1) / np.maximum(hi - lo, 1e-300)
    q = np.clip((points - lo) * scale, 0, 2**MORTON_BITS - 1).astype(np.uint64)
    code = _spread(q[:, 0]) | (_spread(q[:, 1]) << np.uint64(1)) | (_spread(q[:, 2]) << np.uint64(2))
    return np.argsort(code, kind="stable")


def stratify_mesh(triangles: np.ndarray, normals: np.ndarray, spacing: float, rng: np.random.Generator):
    """Positions (N, 3), outward normals (N, 3) and areas (N,) of `mesh_count` points over the triangles
    (F, 3, 3) with unit normals (F, 3)."""
    triangles = np.asarray(triangles, dtype=np.float64)
    total = float(triangle_areas(triangles).sum())  # as `TriangleSurface.area`: the count `check_memory` saw
    n = mesh_count(total, spacing)
    corners, face = _bisect(triangles, np.arange(len(triangles)), SPLIT * spacing)
    order = morton_order(corners.mean(axis=1))
    corners, face = corners[order], face[order]
    area = triangle_areas(corners)
    end = np.cumsum(area)  # ends at `total` to rounding
    u = (np.arange(n) + rng.random(n)) * (float(end[-1]) / n)
    piece = np.minimum(np.searchsorted(end, u, side="right"), len(area) - 1)
    t = np.clip((u - (end[piece] - area[piece])) / area[piece], 0.0, 1.0)
    xi, root = rng.random(n), np.sqrt(t)
    c = corners[piece]
    position = ((1 - root)[:, None] * c[:, 0] + (root * (1 - xi))[:, None] * c[:, 1]
                + (root * xi)[:, None] * c[:, 2])
    return position, np.asarray(normals, dtype=np.float64)[face[piece]], np.full(n, total / n)
