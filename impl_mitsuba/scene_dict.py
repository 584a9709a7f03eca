"""A SPEC §5 scene, filled with a medium, as a Mitsuba 3 scene dictionary.

- the object (analytic sphere; box as the watertight mesh of
  `impl_mitsuba.box_mesh`; half-space as such a box, see `impl_mitsuba.halfspace`; a mesh object
  as its triangles with a grown copy of each, `impl_mitsuba.edge_safe_mesh`) holds a ``homogeneous`` medium behind a ``null``
  (index-matched), ``dielectric`` or Cycles' random-walk boundary (`impl_mitsuba.cycles_boundary`);
- each directional light is a ``directional`` emitter (Mitsuba's ``direction``
  is the direction light travels: minus ours, which points towards the light);
- each occluder is a black ``diffuse`` quad (`impl_mitsuba.box_mesh.quad_mesh`);
- the ``orthographic`` sensor covers the camera's view: Mitsuba's ``look_at``
  puts camera +x on the left and the film's column 0 there, so columns grow
  along ``view x up`` and row 0 is at the top, as in `bssrdf_api.camera`
  (tests/test_mitsuba_scene.py renders a marker to check it);
- ``volpath`` with ``max_depth`` -1 (unbounded; 2 is single scattering) and
  Russian roulette only where it keeps the variance finite (`rr_depth`).

Needs a Mitsuba variant to be set (`impl_mitsuba.variant.choose_variant`).
"""

from __future__ import annotations

import numpy as np

from impl_mitsuba.box_mesh import box_mesh, mesh, quad_mesh
from impl_mitsuba.cycles_boundary import register
from impl_mitsuba.edge_safe_mesh import edge_safe_arrays
from bssrdf_api.mesh import MeshObject
from impl_mitsuba.halfspace import halfspace_box
from bssrdf_api.errors import InputError
from bssrdf_api.scene import Box, Sphere


# Mitsuba's volpath plays Russian roulette with survival q = min(max throughput, 0.95)
# and divides survivors by q: once the throughput is above 0.95, each vertex
# multiplies the weight by albedo / 0.95 and its second moment by albedo^2 / 0.95,
# so for albedo > sqrt(0.95) the estimator has infinite variance (fireflies of
# 10^3 times the mean at albedo 0.99). There paths run until they leave the
# object instead; their weight albedo^n then bounds every sample.
RR_ALBEDO_LIMIT = 0.95**0.5
NO_ROULETTE = 1 << 30
MITSUBA_RR_DEPTH = 5


ROULETTE_MODES = ("auto", "mitsuba", "off")


def rr_depth(medium, roulette: str = "auto") -> int:
    """``volpath``'s ``rr_depth`` for a roulette mode.

    ``auto``: Mitsuba's default (5) unless the albedo exceeds `RR_ALBEDO_LIMIT`,
    then none; ``mitsuba``: always 5 (fast, fireflies at high albedo); ``off``: none.
    """
    if roulette not in ROULETTE_MODES:
        raise InputError("--roulette", f"must be one of {', '.join(ROULETTE_MODES)}, got {roulette!r}")
    if roulette == "auto":
        roulette = "off" if float(max(medium.albedo)) > RR_ALBEDO_LIMIT else "mitsuba"
    return NO_ROULETTE if roulette == "off" else MITSUBA_RR_DEPTH


def medium_dict(medium) -> dict:
    """The ``homogeneous`` medium: sigma_t as an RGB in [0, 1] times ``scale`` (1/mm)."""
    scale = float(np.max(medium.sigma_t))
    phase = {"type": "isotropic"} if medium.g == 0.0 else {"type": "hg", "g": float(medium.g)}
    return {"type": "homogeneous",
            "sigma_t": {"type": "rgb", "value": (medium.sigma_t / scale).tolist()},
            "scale": scale,
            "albedo": {"type": "rgb", "value": medium.albedo.tolist()},
            "phase": phase}


def boundary_dict(medium) -> dict:
    if medium.boundary == "null":
        return {"type": "null"}
    if medium.boundary == "cycles":
        import mitsuba as mi
        return {"type": register(mi.variant()), "ior": float(medium.ior), "alpha": float(medium.roughness)}
    return {"type": "dielectric", "int_ior": float(medium.ior), "ext_ior": 1.0}


def object_dict(scene, medium, margin_scale: float = 1.0):
    """The translucent object with its boundary BSDF and interior medium: a dictionary, or the box's mesh."""
    obj = scene.object
    if isinstance(obj, Sphere):
        return {"type": "sphere", "center": obj.center.tolist(), "radius": float(obj.radius),
                "bsdf": boundary_dict(medium), "interior": medium_dict(medium)}
    if isinstance(obj, MeshObject):
        return mesh(*edge_safe_arrays(obj.vertices, obj.faces),
                    {"bsdf": boundary_dict(medium), "interior": medium_dict(medium)}, "object")
    # a Box, or the HalfSpace's stand-in box: the watertight mesh of `impl_mitsuba.box_mesh`
    lo, hi = (obj.min, obj.max) if isinstance(obj, Box) else halfspace_box(scene, medium, margin_scale)[:2]
    return box_mesh(lo, hi, boundary_dict(medium), medium_dict(medium), name="object")


def occluder_dict(rect):
    """A black diffuse quad through the four corners (`impl_mitsuba.box_mesh.quad_mesh`: no leaking diagonal)."""
    return quad_mesh(rect.corners, {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}},
                     name="occluder")


def light_dict(light) -> dict:
    return {"type": "directional", "direction": (-light.direction).tolist(),
            "irradiance": {"type": "rgb", "value": light.irradiance.tolist()}}


def sensor_dict(camera, spp: int = 1) -> dict:
    """Orthographic sensor: camera space [-1, 1] x [-1/aspect, 1/aspect] scaled to the view width."""
    import mitsuba as mi
    w, h = camera.resolution
    to_world = (mi.ScalarTransform4f().look_at(origin=camera.origin.tolist(), target=camera.target.tolist(),
                                               up=camera.up.tolist())
                @ mi.ScalarTransform4f().scale([0.5 * camera.width, 0.5 * camera.width, 1.0]))
    return {"type": "orthographic", "to_world": to_world,
            "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp}}


def build_scene_dict(scene, medium, max_depth: int = -1, margin_scale: float = 1.0, roulette: str = "auto") -> dict:
    """The whole Mitsuba scene dictionary for `scene` with `medium` in its object.

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
    medium : impl_mitsuba.medium.Medium
    max_depth : int
        ``volpath`` path depth; -1 unbounded, 2 single scattering.
    margin_scale : float
        Scales the half-space box's margin and depth (`impl_mitsuba.halfspace`).
    roulette : str
        Russian roulette mode, see `rr_depth`.
    """
    out = {"type": "scene",
           "integrator": {"type": "volpath", "max_depth": int(max_depth), "rr_depth": rr_depth(medium, roulette)},
           "sensor": sensor_dict(scene.camera), "object": object_dict(scene, medium, margin_scale)}
    for i, rect in enumerate(scene.occluders):
        out[f"occluder_{i}"] = occluder_dict(rect)
    for i, light in enumerate(scene.lights):
        out[f"light_{i}"] = light_dict(light)
    return out
