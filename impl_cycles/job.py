"""A scene as the child process builds it in Cycles: plain lists of triangles, lamps, camera, material.

The shapes are the fast path's (impl_numpy/tessellation.py, same rules, rebuilt here because sibling
implementations do not import each other): a box is its six faces, two triangles each; the half-space
is a box whose top face covers the shading points grown by 1.05 Rm_max on every side and 1.05 Rm_max
deep, so no probe reaches another face; a sphere is Blender's icosphere (`SPHERE_SUBDIVISIONS`,
vertices on the sphere; its bias is measured in docs/cycles.md); a rectangle occluder is two
triangles; a mesh object is its own triangles. Directional lights are sun lamps of angle 0 whose strength is the irradiance.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.camera import camera_frame
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import Box, HalfSpace, Scene, Sphere

HALFSPACE_MARGIN = 1.05  # as impl_numpy.tessellation.HALFSPACE_MARGIN
SPHERE_SUBDIVISIONS = 8  # bmesh icosphere: 20 * 4^(8-1) = 327680 triangles
BOX_QUADS = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))


def box_triangles(lo, hi) -> dict:
    """The box [lo, hi] as 8 corners (index 4 ix + 2 iy + iz) and 12 outward triangles."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    faces = np.array([tri for a, b, c, d in BOX_QUADS for tri in ((a, b, c), (a, c, d))])
    v0, v1, v2 = (corners[faces[:, i]] for i in range(3))
    inward = np.einsum("ij,ij->i", np.cross(v1 - v0, v2 - v0), v0 - 0.5 * (lo + hi)) < 0
    faces[inward] = faces[inward][:, ::-1]
    return {"vertices": corners.tolist(), "faces": faces.tolist()}


def object_geometry(obj, rm_max: float, region_lo, region_hi) -> dict:
    """The object's triangles (a sphere is left to the child: ``{"sphere": ...}``)."""
    if isinstance(obj, Box):
        return box_triangles(obj.min, obj.max)
    if isinstance(obj, HalfSpace):
        margin = HALFSPACE_MARGIN * rm_max
        z = float(obj.center[2])
        lo = [region_lo[0] - margin, region_lo[1] - margin, z - margin]
        hi = [region_hi[0] + margin, region_hi[1] + margin, z]
        return box_triangles(lo, hi)
    if isinstance(obj, MeshObject):  # a mesh object as it is (bssrdf_api.mesh), flat-shaded like the fast path's
        return {"vertices": obj.vertices.tolist(), "faces": obj.faces.tolist()}
    if isinstance(obj, Sphere):
        return {"sphere": {"center": [float(c) for c in obj.center], "radius": float(obj.radius),
                           "subdivisions": SPHERE_SUBDIVISIONS}}
    raise TypeError(f"no Cycles geometry for {type(obj).__name__}")


# Cycles' blue-noise sampler. Its pixels' errors are correlated within a render (the bias test uses
# the renders' image means, impl_cycles.render); TABULATED_SOBOL, a factory-settings scene's value,
# keeps them independent but reads the grey plane 0.1% bright at 256 samples per render
# (docs/cycles.md).
SAMPLING_PATTERN = "BLUE_NOISE"


def scene_job(scene: Scene, material: dict, rm_max: float, region_lo, region_hi, seeds, samples,
              threads: int, sampling_pattern: str = SAMPLING_PATTERN) -> dict:
    """The child's job (impl_cycles/child.py) for `scene` with `material`, one render per seed."""
    view, right, up = camera_frame(scene.camera)
    cam = scene.camera
    return {
        "object": object_geometry(scene.object, rm_max, region_lo, region_hi),
        "material": material,
        "occluders": [{"vertices": np.asarray(o.corners, dtype=np.float64).tolist(), "faces": [[0, 1, 2], [0, 2, 3]]}
                      for o in scene.occluders],
        "lights": [{"direction": [float(x) for x in light.direction],
                    "irradiance": [float(x) for x in light.irradiance]} for light in scene.lights],
        "camera": {"origin": [float(x) for x in cam.origin], "view": view.tolist(), "right": right.tolist(),
                   "up": up.tolist(), "width": float(cam.width), "resolution": [int(r) for r in cam.resolution]},
        "seeds": [int(s) for s in seeds], "samples": [int(n) for n in samples], "threads": int(threads),
        "max_bounces": 0,  # the exit point's direct light only (subsurface is not a bounce)
        "sampling_pattern": sampling_pattern,
    }
