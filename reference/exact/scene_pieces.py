"""Planar scenes as lit convex pieces: faces, shadows, and their difference (SPEC §4).

A box has six rectangular faces; a half-space has one plane, which within
reach of the shading points is a square covering every disk of radius Rm
about them. A face is lit by light l where n . w_l > 0 and no occluder is in
the way: the box is convex, so it never shadows its own lit faces, and the
shadow of a rectangle is its part above the face plane projected along -w_l
onto the plane, a convex polygon (projection preserves convexity). The lit
region is the face minus the union of the shadows, cut into disjoint convex
pieces by `reference.exact.clip`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.exact.clip import clip_halfplane, counter_clockwise, signed_area, subtract_all, without_repeats
from bssrdf_api.scene import Box, HalfSpace, Rectangle


@dataclass(frozen=True, eq=False)
class Face:
    """A planar convex face: origin, in-plane axes e1 x e2 = normal (outward), polygon in (e1, e2)."""

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    normal: np.ndarray
    polygon: np.ndarray  # (M, 2), counter-clockwise seen from outside

    def coordinates(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feet Q of `points` (N, 3) in the face's 2-D frame, (N, 2), and heights |P - Q|, (N,)."""
        rel = points - self.origin
        return np.stack([rel @ self.e1, rel @ self.e2], axis=1), np.abs(rel @ self.normal)


def _rectangle_face(origin, e1, e2, normal, size1, size2) -> Face:
    square = np.array([[0.0, 0.0], [size1, 0.0], [size1, size2], [0.0, size2]])
    return Face(np.asarray(origin, dtype=np.float64), e1, e2, normal, square)


def box_faces(box: Box) -> list[Face]:
    """The six faces of an axis-aligned box, outward normals."""
    axes = np.eye(3)
    extent = box.max - box.min
    faces = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3  # e_j x e_k = e_i
        origin_max = box.min.copy()
        origin_max[i] = box.max[i]
        faces.append(_rectangle_face(origin_max, axes[j], axes[k], axes[i], extent[j], extent[k]))
        faces.append(_rectangle_face(box.min, axes[k], axes[j], -axes[i], extent[k], extent[j]))
    return faces


def halfspace_face(halfspace: HalfSpace, points: np.ndarray, reach: float) -> Face:
    """The plane z = center.z as a square covering every disk of radius `reach` about `points`."""
    lo = points[:, :2].min(axis=0) - 2.0 * reach
    hi = points[:, :2].max(axis=0) + 2.0 * reach
    origin = np.array([lo[0], lo[1], halfspace.center[2]])
    axes = np.eye(3)
    return _rectangle_face(origin, axes[0], axes[1], axes[2], hi[0] - lo[0], hi[1] - lo[1])


def object_faces(obj, points: np.ndarray, reach: float) -> list[Face]:
    """The planar faces of a box or a half-space that can matter for `points`."""
    if isinstance(obj, Box):
        return box_faces(obj)
    if isinstance(obj, HalfSpace):
        return [halfspace_face(obj, points, reach)]
    raise TypeError(f"not a planar object: {obj!r}")


def shadow(face: Face, rect: Rectangle, direction: np.ndarray) -> np.ndarray | None:
    """The shadow of `rect` on the face's plane along -direction (n . direction > 0), or None."""
    n = face.normal
    above = clip_halfplane(rect.corners, -n, -float(n @ face.origin))  # n . (c - origin) >= 0
    if len(above) < 3:
        return None
    height = (above - face.origin) @ n
    foot = above - (height / (n @ direction))[:, None] * direction
    rel = foot - face.origin
    polygon = without_repeats(counter_clockwise(np.stack([rel @ face.e1, rel @ face.e2], axis=1)))
    scale = float(np.max(np.abs(polygon))) ** 2
    return polygon if signed_area(polygon) > 1e-14 * scale else None


def lit_pieces(face: Face, direction: np.ndarray, occluders) -> list[np.ndarray]:
    """Disjoint convex pieces of the face lit by a directional light towards `direction`."""
    if face.normal @ direction <= 0:
        return []
    shadows = [s for s in (shadow(face, rect, direction) for rect in occluders) if s is not None]
    return subtract_all([face.polygon], shadows)
