"""The Embree scenes one render or point estimate needs, built from a scene and a profile.

- ``object``: the translucent object alone (probe rays: occluders are not surface);
- ``shadow``: object and occluders (shadow rays);
- ``occluders``: occluders alone (is a primary hit hidden behind one?), or None.

All three share the local origin (the object's centre, or for the half-space
the centre of the shading points on its plane).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from impl_numpy.embree_scene import RayScene, build_ray_scene
from impl_numpy.tessellation import Mesh, object_mesh, rectangle_mesh
from reference.lobes import BurleyLobe
from bssrdf_api.scene import Box, HalfSpace, Sphere

CACHE_SIZE = 4
BURLEY_CHORD_WARNING = 1e-4  # chord error / Burley d above which the result carries a warning


@dataclass(eq=False)
class EmbreeContext:
    scene: object
    profile: object
    mesh: Mesh
    object: RayScene
    shadow: RayScene
    occluders: RayScene | None

    def describe(self) -> dict:
        """What the tessellation is, for the result's `extra`."""
        return {"triangles": int(len(self.mesh.faces)), "chord_error": self.mesh.chord_error}

    def warnings(self) -> tuple[str, ...]:
        """What the tessellation cannot resolve, recorded with every result.

        A Gaussian lobe sees a facet at depth e below P as a change of order (e / Rm)^2
        (bounded by the chord tolerance); Burley's cusp R ~ 1/r sees it to first order, e / d
        (nightly, sphere, burley:d=0.02: -3.5e-4 relative, detected).
        """
        out = []
        for lobe in self.profile.lobes:
            if isinstance(lobe, BurleyLobe) and self.mesh.chord_error / lobe.d > BURLEY_CHORD_WARNING:
                out.append(f"tessellation: chord error {self.mesh.chord_error:.2g} mm is "
                           f"{self.mesh.chord_error / lobe.d:.1g} of Burley d = {lobe.d:g} mm; "
                           "expect a bias of that relative order")
        return tuple(out)


def local_origin(obj, region_lo, region_hi) -> np.ndarray:
    if isinstance(obj, Sphere):
        return obj.center.copy()
    if isinstance(obj, Box):
        return 0.5 * (obj.min + obj.max)
    centre = 0.5 * (region_lo + region_hi)
    return np.array([centre[0], centre[1], obj.center[2]])


def build_context(scene, profile, region_lo, region_hi) -> EmbreeContext:
    """Meshes and Embree scenes for shading points inside the box [region_lo, region_hi]."""
    rm = profile.rm
    mesh = object_mesh(scene.object, float(rm.min()), float(rm.max()), region_lo, region_hi)
    origin = local_origin(scene.object, region_lo, region_hi)
    occluders = [rectangle_mesh(o.corners) for o in scene.occluders]
    return EmbreeContext(scene, profile, mesh, build_ray_scene([mesh], origin),
                         build_ray_scene([mesh] + occluders, origin),
                         build_ray_scene(occluders, origin) if occluders else None)


_CACHE: OrderedDict = OrderedDict()


def cached_context(scene, profile, region_lo, region_hi) -> EmbreeContext:
    """`build_context`, remembered for the last few (scene, profile[, region]) keys.

    Only the half-space's mesh depends on the region; a sphere's fine mesh is
    reused by every point estimate on it.
    """
    region = (tuple(np.round(region_lo, 9)), tuple(np.round(region_hi, 9))) \
        if isinstance(scene.object, HalfSpace) else None
    key = (scene.digest, profile.spec, region)
    if key not in _CACHE:
        _CACHE[key] = build_context(scene, profile, region_lo, region_hi)
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return _CACHE[key]
