"""One lobe over a convex planar polygon with constant irradiance (SPEC §4).

For a shading point P at height h above the polygon's plane, with foot Q,

    I = ∫_polygon R(|x - P|) 1[|x - P| < Rm] dA
      = ∫_0^sqrt(Rm^2 - h^2) R(sqrt(rho^2 + h^2)) rho Θ(rho) drho,

where Θ(rho) is the angle of the circle of radius rho about Q that lies in the
polygon.

Θ is analytic per edge. The polygon is the signed sum of the triangles
(Q, A, B) over its edges AB (the fan behind the shoelace formula), and the
circle's arc inside triangle (Q, A, B) is the triangle's angle at Q minus the
arc that the edge line cuts off: the line at distance d from Q cuts the arc
|phi - phi_n| < acos(d / rho) about its normal direction phi_n. With angles
measured from phi_n, the triangle's angle at Q is [theta_A, theta_B] and

    Θ(rho) = Σ_edges sign(QAB) [ (theta_B - theta_A) - |[theta_A, theta_B] ∩ [-a, a]| ],
    a = acos(min(1, d / rho)),

which is 2π minus the union of the arcs cut off by the edges' half-planes when
Q is inside a convex polygon, and holds for Q outside or on the boundary too.

The integrand is smooth between the breaks rho = d (a cut starts: a
square-root onset) and rho = |V - Q| (a cut arc passes a vertex: a kink), so
the integral is split there. Below the first break Θ is constant and the
integral is taken over r = sqrt(rho^2 + h^2) instead (rho drho = r dr), where
R(r) r is smooth even for Burley's 1/r profile as h -> 0; beyond it, rho keeps
the branch point of acos(d / rho) at rho = 0 as far from the interval as d
(in r it would be only d^2 / 2h away).
"""

from __future__ import annotations

import numpy as np

from reference.exact.quadrature import integrate_intervals

# Breaks below this fraction of the reach are rounding noise about a break at 0.
_ORIGIN = 1e-12


def polygon_integral(lobe, polygon: np.ndarray, q: np.ndarray, h: np.ndarray, rule) -> np.ndarray:
    """∫ over a convex polygon of R(|x - P|) 1[|x - P| < Rm] dA for many points P.

    Parameters
    ----------
    lobe : a lobe of `reference.lobes`
        Provides ``R(d)`` and ``rm``.
    polygon : ndarray, shape (M, 2)
        Vertices, counter-clockwise, in the plane's 2-D frame.
    q : ndarray, shape (N, 2)
        Feet Q of the points P on the plane, same frame.
    h : ndarray, shape (N,)
        Distances |P - Q| >= 0.
    rule : (x, w)
        Quadrature rule on [0, 1] graded towards 0, where every sub-interval
        has its singularities (`reference.exact.quadrature.graded_rule`).

    Returns
    -------
    ndarray, shape (N,)
    """
    edge = np.roll(polygon, -1, axis=0) - polygon
    length = np.linalg.norm(edge, axis=1)
    tangent = edge / length[:, None]
    outward = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # outward for counter-clockwise order

    rel = polygon[None, :, :] - q[:, None, :]                    # A - Q, (N, M, 2)
    d_signed = np.einsum("nmk,mk->nm", rel, outward)             # > 0 where Q is inside the edge's half-plane
    d = np.abs(d_signed)
    sign = np.sign(d_signed)                                     # orientation of triangle (Q, A, B)
    s_a = np.einsum("nmk,mk->nm", rel, tangent)
    theta_a, theta_b = np.arctan2(s_a, d), np.arctan2(s_a + length, d)
    winding = np.sum(sign * (theta_b - theta_a), axis=1)

    def theta(rho):
        """Θ(rho) for rho of shape (N, ...)."""
        extra = (slice(None),) + (None,) * (rho.ndim - 1)
        rr, dd = rho[..., None], d[extra]
        # a = acos(d / rho), written as atan2(sqrt(rho^2 - d^2), d) to keep precision at rho -> d.
        a = np.arctan2(np.sqrt(np.maximum((rr - dd) * (rr + dd), 0.0)), dd)
        cut = np.maximum(np.minimum(theta_b[extra], a) - np.maximum(theta_a[extra], -a), 0.0)
        return winding.reshape(rho.shape[:1] + (1,) * (rho.ndim - 1)) - np.sum(sign[extra] * cut, axis=-1)

    hh = h[:, None]
    rho_max = np.sqrt(np.maximum((lobe.rm - hh) * (lobe.rm + hh), 0.0))
    breaks = np.concatenate([d, np.linalg.norm(rel, axis=2), rho_max], axis=1)
    # Q on an edge line or at a vertex (a break at 0, up to rounding) starts no cut.
    breaks = np.where(breaks > _ORIGIN * rho_max, breaks, 0.0)
    breaks = np.sort(np.clip(np.concatenate([np.zeros_like(hh), breaks], axis=1), 0.0, rho_max), axis=1)
    first = np.min(np.where(breaks > 0, breaks, np.inf), axis=1, initial=np.inf)
    first = np.where(np.isfinite(first), first, 0.0)

    # Up to the first positive break Θ is constant, and in r = sqrt(rho^2 + h^2) the integrand
    # R(r) r stays smooth even where Burley's R(sqrt(rho^2 + h^2)) rho is peaked (h -> 0).
    r_first = np.stack([h, np.hypot(first, h)], axis=1)
    inner = integrate_intervals(lambda r: lobe.R(r) * r, r_first, rule) * theta(0.5 * first)

    def integrand(rho):
        return lobe.R(np.hypot(rho, h[:, None, None])) * rho * theta(rho)

    starts = np.maximum(breaks, first[:, None])
    return inner + integrate_intervals(integrand, starts, rule)
