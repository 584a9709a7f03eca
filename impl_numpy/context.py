"""The Embree scenes one render or point estimate needs, built from a scene and a profile.

- ``object``: the translucent object alone (probe rays: occluders are not surface);
- ``shadow``: object and occluders (shadow rays; SPEC §1: V is 0 when an occluder
  or the object blocks the light), or None when nothing can block a light: no
  occluder and a convex object (a sphere, a box, a half-space, and their meshes; never a mesh
  object, which may shadow itself), which a ray leaving its lit side (n . w > 0, the only side `irradiance` casts
  from) never meets again. Occluders keep the object in the scene: Embree's
  float32 answer for a ray within an ulp of an occluder's edge depends on the
  scene around it, and the images stay as they were. With a convex object the
  scene carries the occluders' rectangles, which decide the rays far from their
  edges (`impl_numpy.irradiance`). A mesh object with no occluder casts its shadow rays into its
  own probe scene (one BVH, not two: a million triangles' is ~160 MB);
- ``occluders``: occluders alone (is a primary hit hidden behind one?), or None.

All share the local origin (the object's centre (a mesh object's: its bounding box's), or for the half-space the
centre of the shading points on its plane). The Embree scenes are remembered
by mesh (`impl_numpy.tessellation` returns the same mesh for the same shape):
profiles that share a tessellation share them.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from impl_numpy.embree_scene import RayScene, build_ray_scene, to_local
from impl_numpy.tessellation import Mesh, object_mesh, rectangle_mesh
from reference.lobes import BurleyLobe
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import Box, HalfSpace, Sphere

CACHE_SIZE = 4
CONVEX_OBJECTS = (Sphere, Box, HalfSpace)  # objects a shadow ray from their lit side cannot meet again
RAY_SCENE_CACHE_SIZE = 8  # meshes whose Embree scenes are kept (a sphere's: tens of MB; a box's: bytes)
BURLEY_CHORD_WARNING = 1e-4  # chord error / Burley d above which the result carries a warning


@dataclass(eq=False)
class EmbreeContext:
    scene: object
    profile: object
    mesh: Mesh
    object: RayScene
    shadow: RayScene | None
    occluders: RayScene | None

    def ray_scenes(self) -> list[RayScene]:
        """The scenes the probe and shadow rays go to (whose `ray_seconds` a render reports)."""
        return [self.object] + ([self.shadow] if self.shadow not in (None, self.object) else [])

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
    if isinstance(obj, MeshObject):
        return obj.center
    centre = 0.5 * (region_lo + region_hi)
    return np.array([centre[0], centre[1], obj.center[2]])


def build_context(scene, profile, region_lo, region_hi) -> EmbreeContext:
    """Meshes and Embree scenes for shading points inside the box [region_lo, region_hi]."""
    rm = profile.rm
    mesh = object_mesh(scene.object, float(rm.min()), float(rm.max()), region_lo, region_hi)
    return EmbreeContext(scene, profile, mesh, *_ray_scenes(scene, mesh, local_origin(scene.object, region_lo, region_hi)))


def build_ray_scenes(scene, mesh: Mesh, origin: np.ndarray) -> tuple[RayScene, RayScene | None, RayScene | None]:
    """The object, shadow and occluder scenes of `scene` with its object tessellated as `mesh`."""
    occluders = [rectangle_mesh(o.corners) for o in scene.occluders]
    convex = isinstance(scene.object, CONVEX_OBJECTS)
    if not occluders:  # a mesh object that may shadow itself: its shadow rays go to the same scene
        alone = build_ray_scene([mesh], origin)
        return alone, None if convex else alone, None
    shadow = build_ray_scene([mesh] + occluders, origin)
    if convex:  # only the occluders can block: their rectangles decide the rays away from their edges
        shadow.rectangles = to_local(shadow, np.array([o.corners for o in scene.occluders])).astype(np.float64)
    return build_ray_scene([mesh], origin), shadow, build_ray_scene(occluders, origin) if occluders else None


_RAY_SCENES: OrderedDict = OrderedDict()


def _ray_scenes(scene, mesh: Mesh, origin: np.ndarray):
    """`build_ray_scenes`, remembered for the last `RAY_SCENE_CACHE_SIZE` (scene, mesh, origin) keys."""
    key = (scene.digest, mesh, tuple(origin))
    if key not in _RAY_SCENES:
        _RAY_SCENES[key] = build_ray_scenes(scene, mesh, origin)
        while len(_RAY_SCENES) > RAY_SCENE_CACHE_SIZE:
            _RAY_SCENES.popitem(last=False)
    _RAY_SCENES.move_to_end(key)
    return _RAY_SCENES[key]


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
