"""Chandrasekhar's exact reflection of a uniformly lit, isotropically scattering half-space.

For a semi-infinite, index-matched medium of single-scattering albedo alpha
with isotropic phase function, lit by a parallel beam of irradiance E (on a
surface normal to the beam) from direction cosine mu0, the radiance reflected
into direction cosine mu is (Chandrasekhar 1960, *Radiative Transfer*, Dover:
Ch. IV, the law of diffuse reflection for isotropic scattering, with the
incident flux pi F = E / mu0 per unit area normal to the beam)

    I(mu) = (alpha E / (4 pi)) H(mu) H(mu0) / (mu + mu0),

so at normal incidence and exit

    L / E = alpha H(1)^2 / (8 pi).

H is the bounded solution of Chandrasekhar's integral equation (ibid. Ch. V)

    H(mu) = 1 / (1 - (alpha / 2) mu int_0^1 H(mu') / (mu + mu') dmu'),

found here by iterating it on a Gauss-Legendre grid on [0, 1] (from H = 1 the
iteration increases monotonically to the solution for alpha < 1) and
evaluated at any mu by one more application of the right-hand side (Nystrom).
Its zeroth moment is int_0^1 H dmu = (2 / alpha)(1 - sqrt(1 - alpha)) (ibid.
Ch. V), which tests/test_mitsuba_halfspace_exact.py checks to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np

NODES = 96
TOLERANCE = 1e-14
MAX_ITERATIONS = 100_000


def h_function(alpha: float, mu, nodes: int = NODES) -> np.ndarray:
    """Chandrasekhar's H(mu) for isotropic scattering with albedo `alpha` in [0, 1).

    Parameters
    ----------
    alpha : float
        Single-scattering albedo, 0 <= alpha < 1.
    mu : array_like
        Direction cosines in [0, 1].
    nodes : int
        Gauss-Legendre nodes on [0, 1].
    """
    if not 0.0 <= alpha < 1.0:
        raise ValueError(f"albedo must be in [0, 1), got {alpha}")
    x, w = np.polynomial.legendre.leggauss(nodes)
    grid, weights = 0.5 * (x + 1.0), 0.5 * w

    def right_hand_side(points, h):
        integral = (weights * h / (points[:, None] + grid[None, :])).sum(axis=1)
        return 1.0 / (1.0 - 0.5 * alpha * points * integral)

    h = np.ones(nodes)
    for _ in range(MAX_ITERATIONS):
        new = right_hand_side(grid, h)
        if np.max(np.abs(new - h)) < TOLERANCE:
            h = new
            break
        h = new
    mu = np.asarray(mu, dtype=np.float64)
    return right_hand_side(np.atleast_1d(mu).ravel(), h).reshape(mu.shape)


def h_moment(alpha: float, nodes: int = NODES) -> float:
    """int_0^1 H(mu) dmu by the same quadrature (checks `h_function`)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    return float((0.5 * w * h_function(alpha, 0.5 * (x + 1.0), nodes)).sum())


def normal_reflection(alpha: float) -> float:
    """L / E = alpha H(1)^2 / (8 pi): the radiance leaving straight up per unit irradiance from straight above."""
    return alpha * float(h_function(alpha, 1.0)) ** 2 / (8.0 * math.pi)
