"""The outward normal of a mesh object at a point on its surface: the normal of the one face it lies on
(every implementation that takes a shading point on a mesh, `estimate --at`, uses it)."""

from __future__ import annotations

import numpy as np

from bssrdf_api.errors import InputError


def mesh_normal(obj, point, tolerance: float) -> np.ndarray:
    """The normal of the face of mesh object `obj` that `point` lies on, within `tolerance` x its size.

    Raises
    ------
    InputError
        (field ``--at``) If the point is not three finite numbers, is further than the tolerance from
        every face, or lies on an edge or vertex where faces of different normals meet.
    """
    p = np.asarray(point, dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("--at", f"must be three finite numbers X,Y,Z, got {point!r}")
    tol = tolerance * obj.size
    v0, v1, v2 = (obj.vertices[obj.faces[:, i]] for i in range(3))
    near = np.nonzero(np.abs(np.einsum("ij,ij->i", p - v0, obj.normals)) <= tol)[0]
    on = [f for f in near if _in_triangle(p, v0[f], v1[f], v2[f], obj.normals[f], tol)]
    if not on:
        raise InputError("--at", f"{p.tolist()} is not on the mesh's surface (tolerance {tol:.3g} mm)")
    normals = obj.normals[on]
    if np.any(np.abs(normals - normals[0]).max(axis=1) > 1e-9):
        raise InputError("--at", f"{p.tolist()} lies on an edge or vertex of the mesh, where the normal is undefined")
    return normals[0].copy()


def _in_triangle(p, a, b, c, n, tol) -> bool:
    """Whether p (on the plane within tol) is inside triangle abc grown by tol."""
    for u, v in ((a, b), (b, c), (c, a)):
        edge = v - u
        inward = np.cross(n, edge) / np.linalg.norm(edge)
        if np.dot(p - u, inward) < -tol:
            return False
    return True
