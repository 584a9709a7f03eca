"""Shading points: is a point on the object's surface, and what is its normal there?"""

from __future__ import annotations

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.mesh_normal import mesh_normal
from bssrdf_api.scene import Box, HalfSpace, Sphere
from reference.analytic import require_analytic

SURFACE_TOLERANCE = 1e-6  # relative to the object's size (issue 2)


def surface_normal(obj, point) -> np.ndarray:
    """The outward unit normal at `point`, which must lie on the surface of `obj` (a mesh object's:
    the normal of the face it lies on, `bssrdf_api.mesh_normal`).

    Raises
    ------
    InputError
        If the point is further than 1e-6 x the object's size from the surface,
        or lies on an edge of a box or a mesh, where the normal is undefined.
    """
    if isinstance(obj, MeshObject):
        return mesh_normal(obj, point, SURFACE_TOLERANCE)
    require_analytic(obj)
    p = np.asarray(point, dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("--at", f"must be three finite numbers X,Y,Z, got {point!r}")
    tol = SURFACE_TOLERANCE * obj.size
    if isinstance(obj, Sphere):
        offset = p - obj.center
        dist = np.linalg.norm(offset)
        if abs(dist - obj.radius) > tol:
            raise InputError("--at", f"{p.tolist()} is {abs(dist - obj.radius):.3g} mm off the sphere's surface")
        return offset / dist
    if isinstance(obj, HalfSpace):
        gap = abs(p[2] - obj.center[2])
        if gap > tol:
            raise InputError("--at", f"{p.tolist()} is {gap:.3g} mm off the plane z = {obj.center[2]}")
        return np.array([0.0, 0.0, 1.0])
    if isinstance(obj, Box):
        inside = np.all((p >= obj.min - tol) & (p <= obj.max + tol))
        # Per axis the nearer of the two faces: a slab thinner than the tolerance is still two faces.
        near_max = np.abs(p - obj.max) < np.abs(p - obj.min)
        gap = np.where(near_max, np.abs(p - obj.max), np.abs(p - obj.min))
        axes = np.nonzero(gap <= tol)[0]
        if not inside or axes.size == 0:
            raise InputError("--at", f"{p.tolist()} is not on the box's surface (tolerance {tol:.3g} mm)")
        if axes.size > 1:
            raise InputError("--at", f"{p.tolist()} lies on an edge of the box, where the normal is undefined")
        normal = np.zeros(3)
        normal[axes[0]] = 1.0 if near_max[axes[0]] else -1.0
        return normal
    raise TypeError(f"unknown object {obj!r}")
