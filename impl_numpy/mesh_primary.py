"""Shading points on a mesh object: the camera rays' first crossings with its triangles.

Embree finds the face each camera ray meets first (float32, about the local origin); the point is
then that ray's crossing with the face's plane in float64, ``t = (v0 - o) . n / (d . n)``, so it
lies on the mesh to float64 rounding, and its normal is the face's (the mesh is the surface: flat
faces, no interpolated normals).
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.camera import orthographic_rays
from impl_numpy.embree_scene import RayScene, intersect, to_local

CAMERA_TFAR = 1e30


def mesh_primary_hits(scene, ray_scene: RayScene, mesh):
    """Points (H, W, 3), normals (H, W, 3) and mask (H, W) of the camera's view of `mesh`
    (`impl_numpy.tessellation.Mesh`, the one `ray_scene` holds alone)."""
    origins, view = orthographic_rays(scene.camera)
    shape = origins.shape[:2]
    o = origins.reshape(-1, 3)
    dirs = np.broadcast_to(view.astype(np.float32), o.shape).copy()
    _, prim = intersect(ray_scene, to_local(ray_scene, o), dirs, np.full(len(o), CAMERA_TFAR, np.float32))
    mask = prim >= 0
    face = prim[mask]
    n = mesh.normals[face]
    t = np.einsum("ij,ij->i", mesh.vertices[mesh.faces[face, 0]] - o[mask], n) / (n @ view)
    points, normals = np.zeros_like(o), np.zeros_like(o)
    points[mask], normals[mask] = o[mask] + t[:, None] * view, n
    return points.reshape(*shape, 3), normals.reshape(*shape, 3), mask.reshape(shape)


def mesh_view(scene):
    """`mesh_primary_hits` of a scene whose object is a mesh, with an Embree scene of its own (no
    profile needed): what `bssrdf-bench points` writes for an outside renderer."""
    from impl_numpy.embree_scene import build_ray_scene
    from impl_numpy.tessellation import object_triangles
    mesh = object_triangles(scene.object)
    return mesh_primary_hits(scene, build_ray_scene([mesh], scene.object.center), mesh)
