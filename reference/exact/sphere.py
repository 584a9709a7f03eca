"""One lobe over a sphere under one directional light (SPEC §4).

Put the pole of spherical coordinates at the shading point P: a surface point
x is at polar angle gamma (the angle between P and x seen from the centre) and
azimuth psi about P. Then |x - P| = 2 R sin(gamma / 2), dA = R^2 sin(gamma)
dgamma dpsi, and with mu = cos(angle between P's normal and the light) and
s = sqrt(1 - mu^2),

    n(x) . w = a + b cos(psi),   a = mu cos(gamma),   b = s sin(gamma)

(the spherical law of cosines). The ring integral is closed-form,

    g(gamma) = ∫_0^2π max(0, a + b cos psi) dpsi = 2 (a psi* + sqrt(b^2 - a^2)),
    psi* = acos(-a / b)   (= π where the ring is fully lit, 0 where fully dark),

so

    I = R^2 ∫_0^gamma_max R_lobe(2 R sin(gamma/2)) sin(gamma) g(gamma) dgamma,
    gamma_max = 2 asin(min(1, Rm / 2R)).

The ring meets the terminator for |π/2 - theta| < gamma < min(π/2 + theta,
3π/2 - theta) (theta = acos mu), and g has a (gamma - gamma_0)^(3/2) onset at
both ends of that range; the integral is split there, and the rule must be
graded towards both ends of every sub-interval.
"""

from __future__ import annotations

import numpy as np

from reference.exact.quadrature import integrate_intervals


def ring_integral(a, b):
    """∫_0^2π max(0, a + b cos psi) dpsi for b >= 0, elementwise."""
    root = np.sqrt(np.maximum((b - a) * (b + a), 0.0))
    return 2.0 * (a * np.arctan2(root, -a) + root)


def sphere_integral(lobe, radius: float, mu: np.ndarray, rule) -> np.ndarray:
    """∫_sphere R(|x - P|) 1[|x - P| < Rm] max(0, n(x) . w) dA for many points P.

    Parameters
    ----------
    lobe : a lobe of `reference.lobes`
    radius : float
        Sphere radius.
    mu : ndarray, shape (N,)
        Cosine between the outward normal at P and the light direction.
    rule : (x, w)
        Quadrature rule on [0, 1], graded towards both ends
        (``graded_rule(order, levels, both_ends=True)``).

    Returns
    -------
    ndarray, shape (N,)
    """
    mu = np.clip(np.asarray(mu, dtype=np.float64), -1.0, 1.0)
    s = np.sqrt((1.0 - mu) * (1.0 + mu))
    theta = np.arctan2(s, mu)
    gamma_max = 2.0 * np.arcsin(min(1.0, lobe.rm / (2.0 * radius)))
    # The ring crosses the terminator for |π/2 - theta| < gamma < min(π/2 + theta, 3π/2 - theta).
    breaks = np.stack([np.zeros_like(mu), np.abs(0.5 * np.pi - theta), 0.5 * np.pi + theta,
                       1.5 * np.pi - theta, np.full_like(mu, gamma_max)], axis=1)
    breaks = np.sort(np.clip(breaks, 0.0, gamma_max), axis=1)

    def integrand(gamma):
        a = mu[:, None, None] * np.cos(gamma)
        b = s[:, None, None] * np.sin(gamma)
        distance = 2.0 * radius * np.sin(0.5 * gamma)
        return radius**2 * lobe.R(distance) * np.sin(gamma) * ring_integral(a, b)

    return integrate_intervals(integrand, breaks, rule)
