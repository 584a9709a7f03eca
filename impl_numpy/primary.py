"""Shading points of an image: the camera rays' first crossings with the object.

The crossings are taken on the exact shape (`reference.render.primary_hits`,
one float64 ray-shape test per pixel), so every shading point lies on the
true surface, as `estimate_point` requires, and the mask is the reference's
and the exact image's, pixel for pixel. A primary hit hidden behind an
occluder is then removed with an Embree OCCLUDED ray (the built-in scenes
never show an occluder to the camera). The mesh, sized from the shading
points, serves the probe and shadow rays: all but one ray per pixel.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.mesh import MeshObject
from impl_numpy.context import cached_context
from impl_numpy.mesh_primary import mesh_primary_hits
from impl_numpy.embree_scene import occluded, to_local
from bssrdf_api.camera import orthographic_rays
from reference.render import primary_hits


def shading_points(scene, profile):
    """Points (H, W, 3), normals (H, W, 3), mask (H, W), and the Embree context for them."""
    if isinstance(scene.object, MeshObject):  # its mesh does not depend on the shading points
        ctx = cached_context(scene, profile, np.zeros(3), np.zeros(3))
        points, normals, mask = mesh_primary_hits(scene, ctx.object, ctx.mesh)
    else:
        points, normals, mask = primary_hits(scene)
    seen = points[mask]
    lo, hi = (seen.min(axis=0), seen.max(axis=0)) if len(seen) else (np.zeros(3), np.zeros(3))
    if not isinstance(scene.object, MeshObject):
        ctx = cached_context(scene, profile, lo, hi)
    if ctx.occluders is not None and len(seen):
        origins, view = orthographic_rays(scene.camera)
        o = origins[mask]
        length = np.linalg.norm(seen - o, axis=1)
        dirs = np.broadcast_to(view.astype(np.float32), o.shape).copy()
        tfar = (length - ctx.occluders.offset).astype(np.float32)
        hidden = occluded(ctx.occluders, to_local(ctx.occluders, o), dirs, tfar)
        mask = mask.copy()
        mask[mask] = ~hidden
    return points, normals, mask, ctx
