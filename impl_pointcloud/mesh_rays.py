"""Rays on a mesh object through Embree (embreex): the camera's shading points and the points' shadow
rays, for the scenes `reference` cannot trace (docs/point-clouds.md, docs/meshes.md).

Embree works in float32 about a local origin, the mesh's centre, as the fast path does
(docs/embree.md). A camera ray's first face is Embree's; its point is that ray's crossing with the
face's plane in float64 and its normal the face's, so the shading points and the mask are those of
the fast path on the same mesh. A shadow ray (SPEC §1, ``V(x, w_l)``) starts `OFFSET_ULPS` float32
ulps of the scene's extent off the surface along the outward normal (embreex has no tnear: a ray
that starts on a triangle hits it again half the time) and goes to Embree's OCCLUDED query against
the mesh, which may shadow itself, and the occluders (two triangles each). A camera ray that an
occluder blocks before the mesh sees nothing.
"""

from __future__ import annotations

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from bssrdf_api.camera import orthographic_rays
from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import Scene

OFFSET_ULPS = 64     # shadow-ray origins this many float32 ulps of the extent off the surface
FAR = 1e30
CHUNK = 1 << 16      # rays per Embree call
SURFACE_TOLERANCE = 1e-6  # a point this far from the mesh (x its size) is on it (as SPEC §5's analytic shapes)


def _embree(vertices: np.ndarray, faces: np.ndarray, origin: np.ndarray):
    """An Embree scene of the triangles ``vertices[faces]`` about `origin` (float32)."""
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.ascontiguousarray(vertices - origin, dtype=np.float32),
                 np.ascontiguousarray(faces, dtype=np.int32))
    return scene


def check_on_mesh(mesh: MeshObject, point: np.ndarray) -> None:
    """An `InputError` unless `point` lies on a face of `mesh` (within `SURFACE_TOLERANCE` x its size)."""
    tol = SURFACE_TOLERANCE * mesh.size
    t = mesh.triangles()
    e1, e2, d = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], point - t[:, 0]
    height = np.einsum("ij,ij->i", d, mesh.normals)
    g11, g12, g22 = (np.einsum("ij,ij->i", a, b) for a, b in ((e1, e1), (e1, e2), (e2, e2)))
    d1, d2 = np.einsum("ij,ij->i", d, e1), np.einsum("ij,ij->i", d, e2)
    det = g11 * g22 - g12**2
    a, b = (g22 * d1 - g12 * d2) / det, (g11 * d2 - g12 * d1) / det  # barycentrics of the projection
    slack = tol / np.sqrt(np.minimum(g11, g22))
    inside = (a >= -slack) & (b >= -slack) & (a + b <= 1 + slack) & (np.abs(height) <= tol)
    if not inside.any():
        raise InputError("--at", f"{point.tolist()} is not on the mesh's surface (tolerance {tol:.3g} mm)")


def _occluder_triangles(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([o.corners for o in scene.occluders], dtype=np.float64).reshape(-1, 3)
    quads = 4 * np.arange(len(scene.occluders))[:, None]
    return corners, np.concatenate([quads + [0, 1, 2], quads + [0, 2, 3]])


class MeshRays:
    """The Embree scenes of a scene whose object is a `MeshObject`: the mesh alone (camera rays) and
    the mesh with the occluders (shadow rays)."""

    def __init__(self, scene: Scene):
        mesh = scene.object
        if not isinstance(mesh, MeshObject):
            raise TypeError("MeshRays needs a mesh object")
        self.scene, self.mesh, self.origin = scene, mesh, mesh.center
        self.alone = _embree(mesh.vertices, mesh.faces, self.origin)
        if scene.occluders:
            v, f = _occluder_triangles(scene)
            self.occluders = _embree(v, f, self.origin)
            self.shadow = _embree(np.concatenate([mesh.vertices, v]), np.concatenate([mesh.faces, f + len(mesh.vertices)]),
                                  self.origin)
        else:
            self.occluders, self.shadow = None, self.alone
        extent = float(np.max(np.abs(mesh.vertices - self.origin)))
        self.offset = OFFSET_ULPS * float(np.spacing(np.float32(extent)))

    def _local(self, points: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(points - self.origin, dtype=np.float32)

    def _blocked(self, embree, origins: np.ndarray, direction: np.ndarray, tfar) -> np.ndarray:
        """True where something in `embree` lies on ``origins + t direction``, 0 < t <= tfar."""
        out = np.empty(len(origins), dtype=bool)
        d = np.ascontiguousarray(direction, dtype=np.float32)[None]
        for s in range(0, len(origins), CHUNK):
            far = np.full(len(origins[s:s + CHUNK]), FAR, np.float32) if np.isscalar(tfar) else \
                np.ascontiguousarray(tfar[s:s + CHUNK], dtype=np.float32)
            hit = embree.run(self._local(origins[s:s + CHUNK]), d, dists=far, query="OCCLUDED")
            out[s:s + CHUNK] = np.asarray(hit) >= 0  # 0 blocked, -1 free (no `output`: it gives garbage)
        return out

    def primary_hits(self):
        """Points (H, W, 3), normals (H, W, 3) and mask (H, W) of the camera's view of the mesh."""
        origins, view = orthographic_rays(self.scene.camera)
        shape = origins.shape[:2]
        o = origins.reshape(-1, 3)
        hit = self.alone.run(self._local(o), np.ascontiguousarray(np.broadcast_to(view, o.shape), dtype=np.float32),
                             dists=np.full(len(o), FAR, np.float32), output=1)
        mask = hit["primID"] >= 0
        face = hit["primID"][mask]
        n = self.mesh.normals[face]
        t = np.einsum("ij,ij->i", self.mesh.vertices[self.mesh.faces[face, 0]] - o[mask], n) / (n @ view)
        points, normals = np.zeros_like(o), np.zeros_like(o)
        points[mask], normals[mask] = o[mask] + t[:, None] * view, n
        if self.occluders is not None and mask.any():
            seen = np.nonzero(mask)[0]
            mask[seen[self._blocked(self.occluders, o[seen], view, t - self.offset)]] = False
        return points.reshape(*shape, 3), normals.reshape(*shape, 3), mask.reshape(shape)

    def irradiance(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """``E_c(x) = sum_l E_l,c max(0, n . w_l) V(x, w_l)`` at points (n, 3) with outward normals (n, 3)."""
        total = np.zeros((len(points), 3))
        for light in self.scene.lights:
            cos = normals @ light.direction
            lit = np.nonzero(cos > 0)[0]
            if lit.size == 0:
                continue
            free = ~self._blocked(self.shadow, points[lit] + self.offset * normals[lit], light.direction, FAR)
            total[lit[free]] += cos[lit[free], None] * light.irradiance
        return total
