"""Triangle meshes of the scene's shapes, only as fine and as large as the profile needs (SPEC §5).

- sphere: a geodesic sphere (icosahedron faces split into n x n triangles,
  vertices on the sphere), n the smallest that keeps the chord error, the
  largest gap between a facet and the sphere, below `chord_tolerance`;
- box: its six faces, two triangles each (exact, chord error 0);
- half-space: a box whose top face is the plane, covering the shading points
  plus the largest lobe radius on every side and `Rm_max` deep, so no probe
  segment (all within `Rm_k` of its shading point) can reach another face;
- occluder rectangles: two triangles each;
- a mesh object (`bssrdf_api.mesh.MeshObject`): its own triangles, as they are (it is the surface:
  chord error 0), closed and outward by `bssrdf_api.mesh_check`, and in general not convex.

Every mesh is closed (objects) and shares vertices between neighbouring
triangles, so Embree's watertight test leaves no crack on an edge. Every
object mesh is convex (the geodesic sphere's vertices lie on the sphere and
its edges all bend outwards: tests/test_embree_tessellation.py).

Sphere and box meshes are remembered by their parameters (the same `Mesh`,
read-only, for the same sphere and subdivision or the same box): a 300k-triangle
sphere is built once per process, not once per profile, and a mesh's identity
keys its Embree scenes (impl_numpy/context.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import Box, HalfSpace, Sphere

# Chord error bound: relative to the sphere radius (curvature: the facets'
# area and normal deviate by O(eps / R)) and to the smallest lobe radius (a
# facet at depth eps below P changes a lobe of radius Rm by O((eps / Rm)^2)).
CHORD_TOLERANCE_RADIUS = 2e-5
CHORD_TOLERANCE_RM = 1e-3
MAX_SPHERE_SUBDIVISION = 400  # 20 * 400^2 = 3.2M triangles
# Margin beyond Rm_max for the half-space box (no probe reaches a side face).
HALFSPACE_MARGIN = 1.05


@dataclass(frozen=True, eq=False)
class Mesh:
    """An indexed triangle mesh in float64 with outward unit face normals."""

    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray     # (F, 3) int32, counter-clockwise seen from outside
    normals: np.ndarray   # (F, 3) float64 unit, outward
    chord_error: float = 0.0  # largest distance from the mesh to the exact surface
    solid: Sphere | Box | MeshObject | None = None  # the closed shape the mesh bounds (None: an open surface)

    @property
    def convex(self) -> bool:
        """Whether the solid is one of the convex analytic shapes (a mesh object need not be)."""
        return isinstance(self.solid, (Sphere, Box))

    def contains(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inside the solid, and whether that is certain (not within the chord error of the surface);
        the convex solids only."""
        if isinstance(self.solid, Sphere):
            offset = points - self.solid.center
            gap = np.sqrt(np.einsum("ij,ij->i", offset, offset)) - self.solid.radius
            return gap < 0, np.abs(gap) > 2.0 * self.chord_error + 1e-12 * self.solid.radius
        gap = np.max(np.maximum(self.solid.min - points, points - self.solid.max), axis=1)
        return gap < 0, np.abs(gap) > 1e-12 * self.solid.size


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals ``(v1 - v0) x (v2 - v0) / |...|`` of every face."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    n = np.cross(v1 - v0, v2 - v0)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _mesh(vertices, faces, chord_error=0.0, inside=None, solid=None) -> Mesh:
    """Build a mesh, flipping faces whose normal points towards `inside` (a point of the solid)."""
    faces = np.asarray(faces, dtype=np.int32)
    n = face_normals(vertices, faces)
    if inside is not None:
        flip = np.einsum("ij,ij->i", n, vertices[faces[:, 0]] - inside) < 0
        faces[flip] = faces[flip][:, ::-1]
        n[flip] = -n[flip]
    return Mesh(np.ascontiguousarray(vertices, dtype=np.float64), faces, n, float(chord_error), solid)


def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def _split_face(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric grid of one triangle split n x n: weights (P, 3) and triangles (n^2, 3)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    i, j = i[keep], j[keep]
    index = -np.ones((n + 1, n + 1), dtype=np.int64)
    index[i, j] = np.arange(i.size)
    weights = np.stack([n - i - j, i, j], axis=1) / n
    ui, uj = np.nonzero((np.add.outer(np.arange(n + 1), np.arange(n + 1)) < n))
    up = np.stack([index[ui, uj], index[ui + 1, uj], index[ui, uj + 1]], axis=1)
    di, dj = np.nonzero((np.add.outer(np.arange(n + 1), np.arange(n + 1)) < n - 1))
    down = np.stack([index[di + 1, dj], index[di + 1, dj + 1], index[di, dj + 1]], axis=1)
    return weights, np.concatenate([up, down])


@lru_cache(maxsize=2)
def unit_geodesic_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices on the unit sphere and faces of the icosahedron split n x n (20 n^2 triangles);
    remembered, read-only."""
    base_v, base_f = _icosahedron()
    weights, tris = _split_face(n)
    points = np.einsum("pk,fkd->fpd", weights, base_v[base_f]).reshape(-1, 3)
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    faces = (tris[None, :, :] + (np.arange(len(base_f)) * len(weights))[:, None, None]).reshape(-1, 3)
    # Vertices on the icosahedron's edges are generated by both faces: merge them
    # so that neighbouring triangles share their edge exactly.
    _, first, inverse = np.unique(np.round(points * 2.0**40), axis=0, return_index=True, return_inverse=True)
    vertices, faces = points[first], inverse.reshape(-1)[faces]
    vertices.setflags(write=False)
    faces.setflags(write=False)
    return vertices, faces


def sphere_chord_error(radius: float, vertices_unit: np.ndarray, faces: np.ndarray) -> float:
    """Largest gap between a flat facet and the sphere: R (1 - min distance of a facet plane to the centre).

    The deepest point of a facet inscribed in a sphere is the foot of the
    perpendicular from the centre when it falls inside the facet, and a point
    of the facet anyway, so ``R - min_f dist(centre, plane_f)`` bounds the gap.
    """
    n = face_normals(vertices_unit, faces)
    depth = np.abs(np.einsum("ij,ij->i", n, vertices_unit[faces[:, 0]]))
    return float(radius * (1.0 - depth.min()))


def chord_tolerance(radius: float, rm_min: float) -> float:
    """The chord error allowed for a sphere of `radius` under lobes no smaller than `rm_min`."""
    return min(CHORD_TOLERANCE_RADIUS * radius, CHORD_TOLERANCE_RM * rm_min)


def sphere_mesh(sphere: Sphere, tolerance: float) -> Mesh:
    """The coarsest geodesic sphere whose chord error is at most `tolerance`.

    Raises
    ------
    InputError
        If even the finest mesh allowed (``MAX_SPHERE_SUBDIVISION``) misses the
        tolerance: a kernel that small would see the facets, not the sphere.
    """
    # Chord error of a facet of angular size theta is about R theta^2 / 6 with
    # theta ~ 1.2 x 1.107 / n (icosahedron edge angle, stretched by projection).
    n = max(1, math.ceil(1.33 / math.sqrt(6.0 * tolerance / sphere.radius)))
    finest = sphere.radius * (1.33 / MAX_SPHERE_SUBDIVISION) ** 2 / 6.0  # measured: 1.82e-6 R at n = 400
    if finest > tolerance:
        raise InputError("--profile", f"the smallest lobe needs a sphere mesh with chord error <= {tolerance:.3g} mm "
                         f"(1e-3 Rm_min), finer than the embree implementation's limit of "
                         f"{20 * MAX_SPHERE_SUBDIVISION**2} triangles ({finest:.3g} mm); use --impl reference")
    while True:
        n = min(n, MAX_SPHERE_SUBDIVISION)
        if sphere.radius * _unit_chord_error(n) <= tolerance or n >= MAX_SPHERE_SUBDIVISION:
            return geodesic_sphere_mesh(sphere, n)
        n = math.ceil(n * 1.1)


@lru_cache(maxsize=64)
def _unit_chord_error(n: int) -> float:
    """The chord error of the unit geodesic sphere split n x n (a sphere's is R times it, bit for bit:
    `sphere_chord_error`), so the search keeps no coarse mesh."""
    return sphere_chord_error(1.0, *unit_geodesic_sphere(n))


def geodesic_sphere_mesh(sphere: Sphere, n: int) -> Mesh:
    """The icosahedron split n x n and projected on the sphere (20 n^2 triangles); remembered."""
    return _geodesic_sphere_mesh(tuple(map(float, sphere.center)), float(sphere.radius), int(n))


@lru_cache(maxsize=2)  # 300k triangles: ~25 MB each, and its Embree scenes (impl_numpy/context.py) as much again
def _geodesic_sphere_mesh(center: tuple, radius: float, n: int) -> Mesh:
    sphere = Sphere(np.array(center), radius)
    v, f = unit_geodesic_sphere(n)
    return _read_only(_mesh(sphere.center + radius * v, f, radius * _unit_chord_error(n), inside=sphere.center,
                            solid=sphere))


def box_mesh(lo: np.ndarray, hi: np.ndarray) -> Mesh:
    """The six faces of the box [lo, hi], two triangles each; remembered."""
    return _box_mesh(tuple(map(float, lo)), tuple(map(float, hi)))


@lru_cache(maxsize=64)
def _box_mesh(lo: tuple, hi: tuple) -> Mesh:
    lo, hi = np.array(lo), np.array(hi)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    # Corner index = 4 ix + 2 iy + iz; each face as a quad split on a diagonal.
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [tri for a, b, c, d in quads for tri in ((a, b, c), (a, c, d))]
    return _read_only(_mesh(corners, faces, 0.0, inside=0.5 * (lo + hi), solid=Box(lo, hi)))


def _read_only(mesh: Mesh) -> Mesh:
    """A remembered mesh is shared: its arrays are frozen."""
    for a in (mesh.vertices, mesh.faces, mesh.normals):
        a.setflags(write=False)
    return mesh


def halfspace_box(halfspace: HalfSpace, region_lo: np.ndarray, region_hi: np.ndarray, rm_max: float) -> Mesh:
    """A box for the half-space z <= c_z: its top face covers `region` (x, y) grown by Rm_max, Rm_max deep."""
    margin = HALFSPACE_MARGIN * rm_max
    z = halfspace.center[2]
    lo = np.array([region_lo[0] - margin, region_lo[1] - margin, z - margin])
    hi = np.array([region_hi[0] + margin, region_hi[1] + margin, z])
    return box_mesh(lo, hi)


def rectangle_mesh(corners: np.ndarray) -> Mesh:
    """An occluder rectangle as two triangles (one-sided normals are irrelevant for shadows)."""
    return _mesh(np.asarray(corners, dtype=np.float64), [(0, 1, 2), (0, 2, 3)])


@lru_cache(maxsize=4)
def object_triangles(obj: MeshObject) -> Mesh:
    """A mesh object's own triangles as a `Mesh` (faces int32 for Embree); remembered per object."""
    if len(obj.vertices) >= 2**31:
        raise InputError("object", f"has {len(obj.vertices)} vertices, more than Embree's int32 indices allow")
    return _read_only(Mesh(np.ascontiguousarray(obj.vertices), obj.faces.astype(np.int32), np.array(obj.normals),
                           0.0, obj))


def object_mesh(obj, rm_min: float, rm_max: float, region_lo: np.ndarray, region_hi: np.ndarray) -> Mesh:
    """The translucent object's mesh: sphere, box, half-space box (`region` bounds the shading points) or
    the mesh object's own."""
    if isinstance(obj, MeshObject):
        return object_triangles(obj)
    if isinstance(obj, Sphere):
        return sphere_mesh(obj, chord_tolerance(obj.radius, rm_min))
    if isinstance(obj, Box):
        return box_mesh(obj.min, obj.max)
    if isinstance(obj, HalfSpace):
        return halfspace_box(obj, region_lo, region_hi, rm_max)
    raise TypeError(f"no mesh for {type(obj).__name__}")
