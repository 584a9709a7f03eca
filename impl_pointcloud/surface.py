"""The object's surface as pieces the pre-pass can spread points over evenly.

`surface_pieces` is the one place that knows the scene's shapes: a box is six
parallelograms, a sphere one `SphereSurface`, the half-space the part of its plane
within `reach` of what the camera sees (the plane has no end; a renderer would cover
the object it was given, and the harness's half-space is "a box no larger than the
profile and the view require", SPEC §5), a mesh object its triangles (`TriangleSurface`,
stratified by `impl_pointcloud.stratify_mesh`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import Box, HalfSpace, Scene, Sphere
from reference.render import primary_hits


@dataclass(frozen=True, eq=False)
class Parallelogram:
    """The points ``origin + a u + b v``, a, b in [0, 1], with outward unit ``normal``."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray

    @property
    def area(self) -> float:
        return float(np.linalg.norm(np.cross(self.u, self.v)))


@dataclass(frozen=True, eq=False)
class SphereSurface:
    center: np.ndarray
    radius: float

    @property
    def area(self) -> float:
        return 4 * np.pi * self.radius**2


def triangle_areas(triangles: np.ndarray) -> np.ndarray:
    """The areas (F,) of triangles given by their corners (F, 3, 3)."""
    t = triangles
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)


@dataclass(frozen=True, eq=False)
class TriangleSurface:
    """A closed triangle mesh: its faces' corners (F, 3, 3) and unit outward normals (F, 3)."""

    triangles: np.ndarray
    normals: np.ndarray

    @cached_property
    def area(self) -> float:
        return float(triangle_areas(self.triangles).sum())


def _box_faces(box: Box) -> list[Parallelogram]:
    lo, hi = np.asarray(box.min, dtype=np.float64), np.asarray(box.max, dtype=np.float64)
    ext = hi - lo
    faces = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        u, v = np.zeros(3), np.zeros(3)
        u[b], v[c] = ext[b], ext[c]
        for side, corner in ((-1.0, lo), (1.0, hi)):
            origin = lo.copy()
            origin[a] = corner[a]
            normal = np.zeros(3)
            normal[a] = side
            faces.append(Parallelogram(origin, u, v, normal))
    return faces


def _plane_patch(scene: Scene, plane: HalfSpace, reach: float) -> list[Parallelogram]:
    points, _, mask = primary_hits(scene)
    if not mask.any():
        return []
    seen = points[mask]
    lo, hi = seen[:, :2].min(axis=0) - reach, seen[:, :2].max(axis=0) + reach
    z = float(plane.center[2])
    return [Parallelogram(np.array([lo[0], lo[1], z]), np.array([hi[0] - lo[0], 0.0, 0.0]),
                          np.array([0.0, hi[1] - lo[1], 0.0]), np.array([0.0, 0.0, 1.0]))]


def surface_pieces(scene: Scene, reach: float) -> list:
    """The pieces of the translucent object's surface that can contribute to the image.

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
    reach : float
        The profile's largest truncation radius Rm (mm): how far from a shading point a
        point still counts (used for the unbounded half-space).
    """
    obj = scene.object
    if isinstance(obj, Box):
        return _box_faces(obj)
    if isinstance(obj, Sphere):
        return [SphereSurface(np.asarray(obj.center, dtype=np.float64), float(obj.radius))]
    if isinstance(obj, HalfSpace):
        return _plane_patch(scene, obj, reach)
    if isinstance(obj, MeshObject):
        return [TriangleSurface(obj.triangles(), obj.normals)]
    raise InputError("scene", f"point-cloud cannot spread points over a {type(obj).__name__} yet")
