"""The exact L_c(P) of SPEC §1 by the quadratures of SPEC §4.

    L_c(P) = Σ_lights E_l,c Σ_k w[k,c] ∫_S R_k(|x - P|) 1[|x - P| < Rm_k] max(0, n . w_l) V dA

A box or a half-space is a sum over lit convex pieces with constant
n . w_l (`scene_pieces`, `polygon`); a sphere is the ring integral about P
(`sphere`), valid while no occluder can shadow anything within reach.
"""

from __future__ import annotations

import sys

import numpy as np
from tqdm import tqdm

from reference.exact.clip import counter_clockwise
from reference.exact.polygon import polygon_integral
from reference.exact.quadrature import graded_rule
from reference.exact.scene_pieces import lit_pieces, object_faces
from reference.exact.sphere import sphere_integral
from reference.frame import orthonormal_basis
from reference.profile import Profile
from reference.render import primary_hits
from reference.surface import surface_normal
from bssrdf_api.errors import InputError
from bssrdf_api.scene import Box, HalfSpace, Scene, Sphere

# (Gauss-Legendre order, graded levels) per sub-interval; docs/exact.md has the measured errors.
VALUE_RULE = (16, 28)
IMAGE_RULE = (6, 16)
_CHUNK = 256  # shading points per vectorised batch (bounds the temporaries to a few MB)


def exact_value(scene: Scene, profile: Profile, point) -> np.ndarray:
    """L_c(P) at one point on the object's surface, shape (3,), to <= 1e-9 relative.

    Raises
    ------
    InputError
        If the point is off the surface or on an edge (`reference.surface`), or
        the scene has occluders that may shadow a sphere within reach.
    """
    p = np.asarray(point, dtype=np.float64)
    normal = surface_normal(scene.object, p)
    return exact_points(scene, profile, on_surface(scene.object, p[None], normal[None]), VALUE_RULE)[0]


def exact_image(scene: Scene, profile: Profile, progress: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The exact image of the scene's camera: mean (H, W, 3) and mask (H, W).

    Shading points are the first crossings of the camera rays with the object
    (`reference.render.primary_hits`, the same points as the reference render);
    unseen pixels are 0 with mask False. Accuracy: <= 1e-6 relative.
    """
    points, normals, mask = primary_hits(scene)
    mean = np.zeros(points.shape)
    if np.any(mask):
        p = on_surface(scene.object, points[mask], normals[mask])
        mean[mask] = exact_points(scene, profile, p, IMAGE_RULE, progress=progress)
    return mean, mask


def on_surface(obj, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Project points (N, 3) that are on the surface to tolerance exactly onto it."""
    p = np.array(points, dtype=np.float64)
    if isinstance(obj, Sphere):
        rel = p - obj.center
        return obj.center + obj.radius * rel / np.linalg.norm(rel, axis=1, keepdims=True)
    if isinstance(obj, HalfSpace):
        p[:, 2] = obj.center[2]
        return p
    if isinstance(obj, Box):
        axis = np.argmax(np.abs(normals), axis=1)
        rows = np.arange(len(p))
        p[rows, axis] = np.where(normals[rows, axis] > 0, obj.max[axis], obj.min[axis])
        return p
    raise TypeError(f"unknown object {obj!r}")


def exact_points(scene: Scene, profile: Profile, points: np.ndarray, resolution: tuple[int, int],
                 progress: bool = False) -> np.ndarray:
    """L_c at points (N, 3) lying exactly on the object's surface, shape (N, 3).

    `resolution` is the (order, levels) of `graded_rule` on every sub-interval.
    """
    starts = range(0, len(points), _CHUNK)
    bar = tqdm(starts, desc=f"exact {scene.name}", unit="batch", disable=not (progress and sys.stderr.isatty()))
    integrate = _sphere_points if isinstance(scene.object, Sphere) else _planar_points
    return np.concatenate([integrate(scene, profile, points[i:i + _CHUNK], resolution) for i in bar])


def _planar_points(scene: Scene, profile: Profile, points: np.ndarray, resolution) -> np.ndarray:
    rule = graded_rule(*resolution)
    total = np.zeros((len(points), 3))
    for face in object_faces(scene.object, points, profile.rm_max):
        q, h = face.coordinates(points)
        for light in scene.lights:
            cos = float(face.normal @ light.direction)
            for piece in lit_pieces(face, light.direction, scene.occluders):
                # Distance from P to the piece's bounding box: a cheap test of reach.
                gap = np.maximum(np.maximum(piece.min(axis=0) - q, q - piece.max(axis=0)), 0.0)
                dist2 = np.sum(gap**2, axis=1) + h**2
                for k, lobe in enumerate(profile.lobes):
                    near = dist2 < lobe.rm**2
                    if np.any(near):
                        value = polygon_integral(lobe, piece, q[near], h[near], rule)
                        total[near] += cos * value[:, None] * (profile.weights[k] * light.irradiance)
    return total


def _sphere_points(scene: Scene, profile: Profile, points: np.ndarray, resolution) -> np.ndarray:
    rule = graded_rule(*resolution, both_ends=True)
    sphere = scene.object
    _require_unshadowed(scene, points, profile.rm_max)
    unit = (points - sphere.center) / sphere.radius
    total = np.zeros((len(points), 3))
    for light in scene.lights:
        mu = unit @ light.direction
        for k, lobe in enumerate(profile.lobes):
            value = sphere_integral(lobe, sphere.radius, mu, rule)
            total += value[:, None] * (profile.weights[k] * light.irradiance)
    return total


def _require_unshadowed(scene: Scene, points: np.ndarray, reach: float) -> None:
    """Raise unless no occluder can shadow any surface point within `reach` of `points`.

    A shadow ray x + t w (t > 0) from x with |x - P| < reach can only meet an
    occluder that lies partly above w . x >= w . P - reach and whose
    projection along w comes within `reach` of P's.
    """
    for light in scene.lights:
        w = light.direction
        t, b = orthonormal_basis(w)
        for i, rect in enumerate(scene.occluders):
            c = rect.corners
            ahead = np.max(c @ w) > np.min(points @ w) - reach
            flat = counter_clockwise(np.stack([c @ t, c @ b], axis=1))
            near = np.min(_distance_to_convex(np.stack([points @ t, points @ b], axis=1), flat)) < reach
            if ahead and near:
                raise InputError("exact", f"occluders[{i}] may shadow the sphere within reach of the shading "
                                 "point: shadows on a sphere are not supported by the exact quadrature")


def _distance_to_convex(q: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance from points (N, 2) to a convex counter-clockwise polygon (0 inside)."""
    a = polygon
    e = np.roll(polygon, -1, axis=0) - a
    rel = q[:, None, :] - a[None]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    inside = np.all(cross >= 0, axis=1)
    t = np.clip(np.einsum("nmk,mk->nm", rel, e) / np.maximum(np.einsum("mk,mk->m", e, e), 1e-300), 0.0, 1.0)
    nearest = np.linalg.norm(rel - t[..., None] * e[None], axis=2).min(axis=1)
    return np.where(inside, 0.0, nearest)
