"""Shadow rays decided by the occluders' rectangles (impl_numpy/irradiance.py) against Embree's answers.

A ray whose crossing with a rectangle's plane lies well inside it or well
outside is decided without Embree; both tests hold every such decision to
the answer Embree gives for the same float32 ray, the first on rays aimed at
the edges, corners and diagonal of a tilted rectangle, the second on the
sample values of the built-in scenes with occluders.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from impl_numpy.embree_scene import CERTAIN_OFFSETS, build_ray_scene, occluded
from impl_numpy.estimator import sample_values
from impl_numpy.irradiance import BLOCKED, SHADOW_TFAR, UNSURE, _rectangle_shadows
from impl_numpy.primary import shading_points
from impl_numpy.probes import shading_frames
from impl_numpy.tessellation import box_mesh, rectangle_mesh
from reference.profile import parse_profile
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene

ORIGIN = np.array([0.2, -0.1, 0.3])


def _tilted_rectangle():
    """A 2 x 1 rectangle turned 0.3 rad about y and 0.2 about x, above a unit box."""
    cy, sy, cx, sx = np.cos(0.3), np.sin(0.3), np.cos(0.2), np.sin(0.2)
    turn = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array([[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]])
    e1, e2 = turn @ [2.0, 0.0, 0.0], turn @ [0.0, 1.0, 0.0]
    c0 = np.array([-1.0, -0.5, 2.0])
    return np.array([c0, c0 + e1, c0 + e1 + e2, c0 + e2])


def _skewed_strip():
    """A 100 x 0.01 parallelogram whose short side leans by 9e-5 (the parser's right-angle test is relative
    to the longer side): the crossing's coordinates must not assume a right angle."""
    c0 = np.array([-50.0, 0.3, 2.0])
    e1, e2 = np.array([100.0, 0.0, 0.0]), np.array([9e-5, 0.01, 0.0])
    return np.array([c0, c0 + e1, c0 + e1 + e2, c0 + e2])


def _rays_at(corners, direction, rng, n=40_000):
    """float32 ray origins before points on and around the rectangle: near its edges, corners and
    diagonal by 1e-6 ... 1e-1 of its shorter side (a float32 ulp to many margins), anywhere over a
    box twice its size; half a unit before the plane (above the box), or 1e-6 ... 1e-2 before it."""
    c0, e1, e2 = corners[0], corners[1] - corners[0], corners[3] - corners[0]
    short = min(np.linalg.norm(e1), np.linalg.norm(e2))
    u, v = rng.uniform(-0.5, 1.5, n), rng.uniform(-0.5, 1.5, n)
    near = rng.integers(5, size=n)
    jitter = rng.normal(size=n) * 10.0 ** rng.uniform(-6, -1, size=n)
    ju, jv = jitter * short / np.linalg.norm(e1), jitter * short / np.linalg.norm(e2)
    u = np.where(near == 0, rng.integers(2, size=n) + ju, u)   # the edges u = 0, 1
    v = np.where(near == 1, rng.integers(2, size=n) + jv, v)   # the edges v = 0, 1
    u = np.where(near == 2, rng.uniform(0, 1, n), u)
    v = np.where(near == 2, u + jv, v)                         # the diagonal 0-2
    corner = rng.integers(4, size=n)
    u = np.where(near == 3, (corner % 3 > 0) + ju, u)
    v = np.where(near == 3, (corner >= 2) + jv, v)
    points = c0 + u[:, None] * e1 + v[:, None] * e2
    before = np.where(rng.random(n) < 0.8, 0.5, 10.0 ** rng.uniform(-6, -2, size=n))
    return (points - before[:, None] * direction - ORIGIN).astype(np.float32)


CASES = {"tilted, vertical": (_tilted_rectangle, [0.0, 0.0, 1.0]),
         "tilted, oblique": (_tilted_rectangle, [0.3, -0.2, 0.93]),
         "tilted, near grazing": (_tilted_rectangle, [0.9, 0.0, 0.45]),  # |cos| 0.15 to the plane
         "skewed strip, vertical": (_skewed_strip, [0.0, 0.0, 1.0])}


@pytest.mark.parametrize("case", CASES)
def test_sure_decisions_are_embrees_answers_at_edges_corners_and_the_diagonal(case):
    """Every ray the rectangle decides gets Embree's answer for the same float32 ray (with the object in
    the scene, which the rays pass above), a tenth of them at least."""
    make, direction = CASES[case]
    corners = make()
    scene = build_ray_scene([box_mesh(np.full(3, -0.5), np.full(3, 0.5)), rectangle_mesh(corners)], ORIGIN)
    rectangles = (corners[None] - ORIGIN).astype(np.float32).astype(np.float64)
    w = np.asarray(direction) / np.linalg.norm(direction)
    origins = _rays_at(corners, w, np.random.default_rng(5))
    w32 = w[None].astype(np.float32)
    status = _rectangle_shadows(origins, w32, rectangles, CERTAIN_OFFSETS * scene.offset)
    embree = occluded(scene, origins, w32, SHADOW_TFAR)
    sure = status != UNSURE
    np.testing.assert_array_equal(status[sure] == BLOCKED, embree[sure])
    assert 0.1 < embree.mean() < 0.9 and sure.mean() > 0.1, (embree.mean(), sure.mean())  # most rays aim at edges


@pytest.mark.parametrize("name", ["plane", "slab", "slab-thin", "slab-thick"])
def test_rectangles_change_no_sample_value(name):
    """The built-in scenes with occluders: the same sample values, bit for bit, with the rectangles
    deciding the shadow rays as with Embree answering them all, for at most 5% of the Embree rays."""
    points, normals, mask, ctx = shading_points(load_scene(name), parse_profile("skin"))
    every_ray = dataclasses.replace(ctx, shadow=dataclasses.replace(ctx.shadow, rectangles=None))
    P, frames = np.repeat(points[mask][::5], 64, axis=0), np.repeat(shading_frames(normals[mask][::5]), 64, axis=0)
    for strategy in ("mis-uniform/mis/all", "normal/single/reservoir-4", "cycles-2.8"):
        decided, cast = (sample_values(c, Strategy.parse(strategy), P, frames, np.random.default_rng(1))
                         for c in (ctx, every_ray))
        assert np.array_equal(decided.values, cast.values), strategy
        assert decided.shadow_rays <= 0.05 * cast.shadow_rays, (strategy, decided.shadow_rays, cast.shadow_rays)
