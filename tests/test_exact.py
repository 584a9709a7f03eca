"""The exact values of SPEC §4 against closed forms and independent brute-force quadratures.

Every check is deterministic. The references integrate in Cartesian
coordinates on the face (nested adaptive quad, or a Gaussian's erf along lines
and adaptive quad across them) instead of the polar Θ(rho) of `reference.exact`;
the sphere reference integrates n(x) . w from the 3-D geometry instead of the
closed-form ring integral. Shadows are checked separately: the lit pieces
must agree with `reference.lighting`'s shadow rays point by point.
"""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special

from reference.exact import exact_image, exact_value
from reference.exact.scene_pieces import box_faces, lit_pieces
from reference.exact.value import IMAGE_RULE, VALUE_RULE, exact_points
from reference.lighting import irradiance
from reference.lobes import BurleyLobe
from reference.profile import parse_profile
from reference.render import primary_hits
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene, parse_scene

VALUE_RTOL = 1e-9   # the documented accuracy of exact_value
IMAGE_RTOL = 1e-6   # the documented accuracy of exact_image
GAUSSIAN_PLANE = -math.expm1(-6.23)  # a Gaussian truncated at sqrt(12.46 v) keeps 1 - e^-6.23


def scene_from(name: str, **changes):
    """A built-in scene with some top-level tables replaced."""
    data = copy.deepcopy(load_scene(name).canonical)
    data.update(changes)
    return parse_scene(data)


def relative(value, reference):
    value, reference = np.asarray(value, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    return np.max(np.abs(value - reference) / np.abs(reference))


@pytest.mark.parametrize("v", [1e-6, 0.01, 3.0])
def test_whole_plane_gaussian_keeps_all_but_exp_minus_6_23(v):
    plane = scene_from("plane", occluders=[])
    value = exact_value(plane, parse_profile(f"gaussian:v={v}"), [0.3, -0.7, 0.0])
    assert relative(value, GAUSSIAN_PLANE) <= 1e-12


def test_whole_plane_cubic_is_one_and_burley_is_its_truncated_mass():
    plane = scene_from("plane", occluders=[])
    assert relative(exact_value(plane, parse_profile("cubic:R=0.3"), [0.1, 0.2, 0.0]), 1.0) <= 1e-12
    burley_mass = 1.0 - 0.25 * math.exp(-16.0) - 0.75 * math.exp(-16.0 / 3.0)  # F_inf(16 d)
    assert relative(exact_value(plane, parse_profile("burley:d=0.02"), [0.1, 0.2, 0.0]), burley_mass) <= 1e-12


def _half_plane_cartesian(lobe, x0):
    """∫_{x > 0, |x - P| < Rm} R(|x - P|) dA for P = (x0, 0, 0), by nested adaptive quad in x and y.

    Both quadratures are told about P (the cubic's cone tip |x - P| is a kink).
    """
    rm = lobe.rm

    def line(x):
        half = math.sqrt(max(rm * rm - (x - x0) ** 2, 0.0))
        with warnings.catch_warnings():  # next to x0 the cusp at y = 0 costs quad digits below 1e-11
            warnings.simplefilter("ignore", integrate.IntegrationWarning)
            return integrate.quad(lambda y: float(lobe.R(math.hypot(x - x0, y))), -half, half, points=[0.0],
                              epsabs=1e-14, epsrel=1e-11, limit=200)[0]

    lo = max(0.0, x0 - rm)
    return integrate.quad(line, lo, x0 + rm, points=[x0] if lo < x0 else None, epsabs=1e-14, epsrel=1e-12,
                          limit=200)[0]


@pytest.mark.parametrize("spec", ["gaussian:v=0.01", "cubic:R=0.3"])
@pytest.mark.parametrize("x0", [-0.2, -0.05, 0.0, 0.05, 0.2])
def test_half_plane_matches_cartesian_quadrature(spec, x0):
    """The `plane` scene's shadow step: a half-plane against a 2-D brute force."""
    profile = parse_profile(spec)
    expected = _half_plane_cartesian(profile.lobes[0], x0)
    assert relative(exact_value(load_scene("plane"), profile, [x0, 0.3, 0.0]), expected) <= VALUE_RTOL


@pytest.mark.parametrize("h", [0.0, 1e-6, 0.01])
@pytest.mark.parametrize("x0", [-0.05, 0.0, 0.01])
def test_burley_half_plane_at_height_matches_polar_quad(x0, h):
    """Burley's R ~ 1/r is peaked at rho ~ h: a half-plane x > 0 lit at depth h below P = (x0, y, 0).

    h = 0 is the `plane` scene; h > 0 a slab of thickness h lit from behind
    with the shadow step over x < 0. Reference: the half-plane's arc angle
    Θ(rho) = 2π - 2 acos(x0 / rho) (x0 >= 0) or 2 acos(-x0 / rho) (x0 < 0),
    integrated by adaptive quadrature told where its features are.
    """
    lobe = BurleyLobe(0.02)
    box = {"shape": "box", "min": [-3.0, -3.0, -h], "max": [3.0, 3.0, 0.0]}
    scene = scene_from("slab-thin", object=box) if h else load_scene("plane")
    u = abs(x0)

    def theta(rho):
        cut = math.acos(min(1.0, u / rho))
        return 2 * math.pi - 2 * cut if x0 >= 0 else 2 * cut

    rho_max = math.sqrt(lobe.rm**2 - h * h)
    features = [p for p in (h, u, 10 * h, 10 * u) if 0 < p < rho_max]
    expected, _ = integrate.quad(lambda rho: float(lobe.R(math.hypot(rho, h))) * rho * theta(rho), 0.0, rho_max,
                                 points=features or None, epsabs=0.0, epsrel=1e-13, limit=500)
    value = exact_value(scene, parse_profile("burley:d=0.02"), [x0, 0.2, 0.0])
    assert relative(value, expected) <= VALUE_RTOL


def _sphere_brute_force(lobe, radius, mu):
    """∫ over the sphere of R(|x - P|) max(0, n(x) . w) dA from the 3-D geometry, by nested quad."""
    p = np.array([0.0, 0.0, radius])
    w = np.array([math.sqrt(1 - mu * mu), 0.0, mu])
    gamma_max = 2 * math.asin(min(1.0, lobe.rm / (2 * radius)))

    def ring(gamma):
        def f(psi):
            n = np.array([math.sin(gamma) * math.cos(psi), math.sin(gamma) * math.sin(psi), math.cos(gamma)])
            return float(lobe.R(np.linalg.norm(radius * n - p))) * max(0.0, float(n @ w))
        a, b = mu * math.cos(gamma), math.sqrt(1 - mu * mu) * math.sin(gamma)
        kink = [math.acos(-a / b)] if b > abs(a) else None  # where the ring crosses the terminator
        return 2 * integrate.quad(f, 0.0, math.pi, points=kink, epsabs=1e-15, epsrel=1e-13, limit=200)[0]

    theta = math.acos(mu)
    splits = [g for g in (abs(math.pi / 2 - theta), math.pi / 2 + theta, 1.5 * math.pi - theta) if 0 < g < gamma_max]
    value, _ = integrate.quad(lambda g: radius**2 * math.sin(g) * ring(g), 0.0, gamma_max, points=splits or None,
                              epsabs=0.0, epsrel=1e-12, limit=200)
    return value


@pytest.mark.parametrize("spec, mu", [("gaussian:v=0.3", 0.3), ("burley:d=0.1", -0.3), ("cubic:R=2.5", 0.0)])
def test_sphere_matches_geometric_brute_force(spec, mu):
    """The ring integral in closed form against the 3-D integrand, lit cap to dark side."""
    profile = parse_profile(spec)
    light = {"type": "directional", "direction": [math.sqrt(1 - mu * mu), 0.0, mu], "irradiance": [1.0, 1.0, 1.0]}
    sphere = scene_from("sphere", lights=[light])
    expected = _sphere_brute_force(profile.lobes[0], 1.0, mu)
    assert relative(exact_value(sphere, profile, [0.0, 0.0, 1.0]), expected) <= VALUE_RTOL


def test_large_sphere_tends_to_the_plane():
    """|L(R) - L(plane)| falls like 1/R^2 (curvature) and reaches the plane limit."""
    gaussian = parse_profile("gaussian:v=0.01")
    light = {"type": "directional", "direction": [0.0, 0.0, 1.0], "irradiance": [1.0, 1.0, 1.0]}
    gaps = []
    for radius in (10.0, 100.0, 1000.0):
        sphere = scene_from("sphere", lights=[light], object={"shape": "sphere", "center": [0.0, 0.0, 0.0],
                                                              "radius": radius})
        gaps.append(abs(exact_value(sphere, gaussian, [0.0, 0.0, radius])[0] - GAUSSIAN_PLANE))
    assert gaps[2] < 1e-7
    assert 50 < gaps[0] / gaps[1] < 200 and 50 < gaps[1] / gaps[2] < 200


def _gaussian_line(v, rm, x, y0, lo, hi, height2):
    """∫_lo^hi exp(-(x^2 + (y - y0)^2 + height2) / 2v) / (2 π v) dy, clipped to the disk of radius rm."""
    half = math.sqrt(max(rm * rm - x * x - height2, 0.0))
    lo, hi = max(lo, y0 - half), min(hi, y0 + half)
    if hi <= lo:
        return 0.0
    s = math.sqrt(2 * v)
    return math.exp(-(x * x + height2) / (2 * v)) / (2 * math.pi * v) * s * math.sqrt(math.pi) / 2 * (
        special.erf((hi - y0) / s) - special.erf((lo - y0) / s))


def _gaussian_over_polygon(lobe, polygon, q, height):
    """∫ over a convex polygon of a truncated Gaussian lobe about (q, height), in Cartesian coordinates.

    Inner integral along y: erf between the polygon's chord ends, clipped to
    the disk. Outer integral over x: adaptive quad, told the kinks (vertices,
    the disk's ends, where the circle crosses an edge).
    """
    v, rm = lobe.v, lobe.rm
    rho = math.sqrt(max(rm * rm - height**2, 0.0))
    lo, hi = max(polygon[:, 0].min(), q[0] - rho), min(polygon[:, 0].max(), q[0] + rho)
    if hi <= lo:
        return 0.0
    edges = list(zip(polygon, np.roll(polygon, -1, axis=0)))

    def line(x):
        ys = [a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]) for a, b in edges
              if a[0] != b[0] and (a[0] - x) * (b[0] - x) <= 0]
        return _gaussian_line(v, rm, x - q[0], q[1], min(ys), max(ys), height**2)

    kinks = list(polygon[:, 0])
    for a, b in edges:  # circle-edge crossings: |a + t (b - a) - q| = rho
        d, f = b - a, a - q
        disc = (f @ d) ** 2 - (d @ d) * (f @ f - rho * rho)
        if disc > 0:
            kinks += [a[0] + t * d[0] for t in ((-(f @ d) + sgn * math.sqrt(disc)) / (d @ d) for sgn in (-1, 1))
                      if 0 < t < 1]
    kinks = sorted(x for x in kinks if lo < x < hi)
    return integrate.quad(line, lo, hi, points=kinks or None, epsabs=1e-15, epsrel=1e-13, limit=500)[0]


def _gaussian_scene_brute_force(scene, profile, p, faces):
    """Σ_lights E_l Σ_lobes w_k cos Σ_pieces ∫ Gaussian_k, each piece by `_gaussian_over_polygon`."""
    total = np.zeros(3)
    for face in faces:
        q, h = face.coordinates(p[None])
        for light in scene.lights:
            cos = face.normal @ light.direction
            for piece in lit_pieces(face, light.direction, scene.occluders):
                for lobe, w in zip(profile.lobes, profile.weights):
                    total += cos * light.irradiance * w * _gaussian_over_polygon(lobe, piece, q[0], h[0])
    return total


def test_corner_three_faces_match_cartesian_quadrature():
    """A point near an edge of the cube: its own face, the adjacent face (height h), the far faces."""
    scene, profile = load_scene("corner"), parse_profile("gaussian:v=0.05")
    p = np.array([0.38, -0.2, 0.5])
    expected = _gaussian_scene_brute_force(scene, profile, p, box_faces(scene.object))
    assert relative(exact_value(scene, profile, p), expected) <= VALUE_RTOL


def _two_lights_two_occluders():
    """A slab lit from behind by two coloured lights, with two tilted occluders casting overlapping shadows."""
    lights = [{"type": "directional", "direction": (np.array([0.3, 0.1, -1.0]) / math.sqrt(1.1)).tolist(),
               "irradiance": [1.0, 0.5, 0.25]},
              {"type": "directional", "direction": (np.array([-0.2, 0.4, -1.0]) / math.sqrt(1.2)).tolist(),
               "irradiance": [0.2, 0.6, 1.0]}]
    occluders = [{"shape": "rectangle", "corners": [[-2.0, -2.0, -1.0], [0.05, -2.0, -1.2], [0.05, 2.0, -1.2],
                                                    [-2.0, 2.0, -1.0]]},
                 {"shape": "rectangle", "corners": [[-0.1, 0.05, -0.5], [0.3, 0.05, -0.5], [0.3, 0.4, -0.7],
                                                    [-0.1, 0.4, -0.7]]}]
    return scene_from("slab", object={"shape": "box", "min": [-1.0, -1.0, -0.2], "max": [1.0, 1.0, 0.0]},
                      lights=lights, occluders=occluders)


def _inside_any(pieces, uv):
    """How many of the convex counter-clockwise pieces contain each point (N, 2)."""
    count = np.zeros(len(uv), dtype=int)
    for piece in pieces:
        edge = np.roll(piece, -1, axis=0) - piece
        rel = uv[:, None, :] - piece[None]
        count += np.all(edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0] >= 0, axis=1)
    return count


def test_lit_pieces_agree_with_ray_traced_shadows():
    """The lit pieces of the back face are disjoint and are exactly where shadow rays escape.

    Catches a wrong projection of an occluder, a wrong side of a clip, or a
    shadow subtracted twice; 40 000 uniform points per light, no exceptions.
    """
    scene = _two_lights_two_occluders()
    back = next(f for f in box_faces(scene.object) if f.normal[2] < 0)
    uv = np.random.default_rng(3).random((40_000, 2)) * 2.0
    points = back.origin + uv[:, :1] * back.e1 + uv[:, 1:] * back.e2
    for light in scene.lights:
        count = _inside_any(lit_pieces(back, light.direction, scene.occluders), uv)
        single = parse_scene({**scene.canonical, "lights": [{"type": "directional",
                                                             "direction": light.direction.tolist(),
                                                             "irradiance": [1.0, 1.0, 1.0]}]})
        lit = irradiance(single, points, np.broadcast_to(back.normal, points.shape))[:, 0] > 0
        assert np.all(count <= 1) and np.array_equal(count == 1, lit)
        assert 0.1 < lit.mean() < 0.9


def test_two_lights_two_occluders_match_cartesian_quadrature():
    """Skin under two coloured lights and overlapping shadows, at height 0.2 above the lit face."""
    scene, profile = _two_lights_two_occluders(), parse_profile("skin")
    p = np.array([0.05, 0.02, 0.0])
    expected = _gaussian_scene_brute_force(scene, profile, p, box_faces(scene.object))
    assert relative(exact_value(scene, profile, p), expected) <= VALUE_RTOL


@pytest.mark.parametrize("name, spec", [("corner", "skin"), ("sphere", "burley:d=0.02"), ("slab-thin", "skin")])
def test_image_matches_exact_value_at_sampled_pixels(name, spec):
    scene, profile = load_scene(name), parse_profile(spec)
    mean, mask = exact_image(scene, profile)
    points, _, hit = primary_hits(scene)
    assert np.array_equal(mask, hit) and np.all(mean[~mask] == 0)
    rows, cols = np.nonzero(mask)
    for i in np.random.default_rng(7).choice(len(rows), size=8, replace=False):
        r, c = rows[i], cols[i]
        assert relative(mean[r, c], exact_value(scene, profile, points[r, c])) <= IMAGE_RTOL


@pytest.mark.parametrize("spec", ["burley:d=0.02", "skin"])
def test_image_rule_holds_as_the_point_closes_in_on_an_edge(spec):
    """The image rule's worst case: P at 1e-10 to 0.3 mm from a cube edge, and from a vertex.

    The arc that the nearby edge cuts off varies on the scale of that distance,
    and Burley's R(rho) rho is largest at rho -> 0, so every scale matters;
    a rule with too few graded levels fails here first (measured: 8 x 7
    pieces gives 3e-5).
    """
    scene, profile = load_scene("corner"), parse_profile(spec)
    delta = np.logspace(-10, -0.5, 12)
    edge = np.stack([0.5 - delta, np.full_like(delta, 0.08), np.full_like(delta, 0.5)], axis=1)
    vertex = np.stack([0.5 - delta, 0.5 - 0.7 * delta, np.full_like(delta, 0.5)], axis=1)
    points = np.concatenate([edge, vertex])
    # Pixels may lie nearer an edge than `surface_normal` accepts for `exact_value`: call the rules directly.
    image = exact_points(scene, profile, points, IMAGE_RULE)
    assert relative(image, exact_points(scene, profile, points, VALUE_RULE)) <= IMAGE_RTOL


def test_sphere_with_an_occluder_within_reach_is_refused():
    blocker = {"shape": "rectangle", "corners": [[-2.0, -2.0, 3.0], [2.0, -2.0, 3.0], [2.0, 2.0, 3.0],
                                                 [-2.0, 2.0, 3.0]]}
    with pytest.raises(InputError, match="not supported"):
        exact_value(scene_from("sphere", occluders=[blocker]), parse_profile("gaussian:v=0.01"), [0.0, 0.0, 1.0])


def test_sphere_with_an_occluder_out_of_reach_is_integrated():
    far = {"shape": "rectangle", "corners": [[20.0, -1.0, 3.0], [22.0, -1.0, 3.0], [22.0, 1.0, 3.0],
                                             [20.0, 1.0, 3.0]]}
    profile = parse_profile("gaussian:v=0.01")
    value = exact_value(scene_from("sphere", occluders=[far]), profile, [0.0, 0.0, 1.0])
    assert np.array_equal(value, exact_value(load_scene("sphere"), profile, [0.0, 0.0, 1.0]))


def test_point_off_the_surface_is_refused():
    with pytest.raises(InputError):
        exact_value(load_scene("corner"), parse_profile("skin"), [0.5, 0.1, 0.6])
