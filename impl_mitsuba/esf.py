"""Edge-spread function of a truncated Gaussian lobe: its integral over a half-plane.

For a shading point at signed distance x from the edge of the lit half-plane
(x > 0 inside), SPEC §4's polar form about the point gives, with the lobe
R(rho) = exp(-rho^2 / 2v) / (2 pi v) truncated at Rm = sqrt(12.46 v):

    S(a) = int_a^Rm R(rho) rho 2 arccos(a / rho) d rho        (a = |x| < Rm, else 0)
    H(x) = T - S(x)  for x >= 0,     H(x) = S(-x)  for x < 0
    T    = 1 - exp(-Rm^2 / 2v)                                 (the truncated total)

S is computed by Gauss-Legendre quadrature after rho = a + (Rm - a) s^2,
which removes the square-root behaviour of arccos(a / rho) at rho = a (the
integrand is smooth in s), to ~1e-12 relative with 48 nodes.
"""

from __future__ import annotations

import numpy as np

from reference.lobes import GaussianLobe

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(48)
_S = 0.5 * (_NODES + 1.0)
_W = 0.5 * _WEIGHTS


def halfplane_integral(v: float, x) -> np.ndarray:
    """H(x): the truncated Gaussian lobe of variance `v` integrated over the lit half-plane.

    Parameters
    ----------
    v : float
        Lobe variance (mm^2).
    x : array_like
        Signed distance of the shading point from the edge (> 0 lit).
    """
    lobe = GaussianLobe(v)
    rm = lobe.rm
    x = np.asarray(x, dtype=np.float64)
    a = np.minimum(np.abs(x), rm)[..., None]
    rho = a + (rm - a) * _S**2
    integrand = lobe.R(rho) * rho * 2.0 * np.arccos(np.minimum(a / rho, 1.0)) * 2.0 * (rm - a) * _S
    shadowed = integrand @ _W
    total = -np.expm1(-rm * rm / (2.0 * v))
    return np.where(x >= 0, total - shadowed, shadowed)


def esf_basis(variances, x) -> np.ndarray:
    """Matrix (len(x), len(variances)) of half-plane integrals, one column per lobe."""
    return np.stack([halfplane_integral(v, x) for v in variances], axis=-1)
