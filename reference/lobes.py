"""Diffusion-profile lobes (SPEC §2), float64 and stable over their whole range.

Each lobe is an area density on the plane, R(d), that integrates to 1 over the
untruncated plane. Sampling is truncated at the lobe's radius `rm`:
`pdf_disk` is the area density of the disk sample on the disk of radius `rm`,
`cdf` its radial CDF and `warp` the inverse of that CDF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reference.rootfind import solve_monotone

# King et al. 2013, "BSSRDF Importance Sampling": Rm = sqrt(12.46 v) keeps all
# but exp(-6.23) ~ 0.2% of a Gaussian's energy (the talk's printed "v/12.46"
# lost the square root; Cycles' bssrdf.h says the same).
GAUSSIAN_RM_FACTOR = 12.46
# Christensen & Burley 2015, "Approximate Reflectance Profiles": 16 d truncates
# the profile where it has fallen below 1e-3 of its energy.
BURLEY_RM_FACTOR = 16.0


def _below_rm(r, rm):
    """Clamp sampled radii strictly inside [0, rm): the probe chord stays non-empty."""
    return np.minimum(r, np.nextafter(rm, 0.0))


@dataclass(frozen=True)
class GaussianLobe:
    """R(d) = exp(-d^2 / 2v) / (2 pi v), truncated at Rm = sqrt(rm_k v).

    ``rm_k`` is the truncation multiplier, 12.46 by default (SPEC §2); other values
    are an experiment (docs/claims.md): the truncation keeps all but exp(-rm_k / 2)
    of the lobe's energy on the plane.
    """

    v: float
    rm_k: float = GAUSSIAN_RM_FACTOR

    @property
    def rm(self) -> float:
        return math.sqrt(self.rm_k * self.v)

    @property
    def spec(self) -> str:
        extra = "" if self.rm_k == GAUSSIAN_RM_FACTOR else f",rm_k={self.rm_k!r}"
        return f"gaussian:v={self.v!r}{extra}"

    def _truncated_mass(self) -> float:
        return -math.expm1(-self.rm**2 / (2.0 * self.v))

    def R(self, d):
        d = np.asarray(d, dtype=np.float64)
        return np.exp(-d * d / (2.0 * self.v)) / (2.0 * math.pi * self.v)

    def pdf_disk(self, r):
        r = np.asarray(r, dtype=np.float64)
        return np.where(r < self.rm, self.R(r) / self._truncated_mass(), 0.0)

    def cdf(self, r):
        r = np.minimum(np.asarray(r, dtype=np.float64), self.rm)
        return -np.expm1(-r * r / (2.0 * self.v)) / self._truncated_mass()

    def cdf_plane(self, r):
        """Radial CDF of the untruncated lobe (peers that truncate elsewhere use it)."""
        r = np.asarray(r, dtype=np.float64)
        return -np.expm1(-r * r / (2.0 * self.v))

    def warp_plane(self, xi):
        """Inverse of `cdf_plane`: a radius from the untruncated lobe."""
        return np.sqrt(-2.0 * self.v * np.log1p(-np.asarray(xi, dtype=np.float64)))

    def warp(self, xi):
        # r(xi) = sqrt(-2 v log(1 - xi (1 - exp(-Rm^2 / 2v)))), SPEC §2.
        xi = np.asarray(xi, dtype=np.float64)
        r = np.sqrt(-2.0 * self.v * np.log1p(xi * math.expm1(-self.rm**2 / (2.0 * self.v))))
        return _below_rm(r, self.rm)


@dataclass(frozen=True)
class CubicLobe:
    """R(d) = 10 (R - d)^3 / (pi R^5) for d < R (Cycles' cubic falloff)."""

    R_max: float

    @property
    def rm(self) -> float:
        return self.R_max

    @property
    def spec(self) -> str:
        return f"cubic:R={self.R_max!r}"

    def R(self, d):
        d = np.asarray(d, dtype=np.float64)
        return np.where(d < self.R_max, 10.0 * (self.R_max - d) ** 3 / (math.pi * self.R_max**5), 0.0)

    def pdf_disk(self, r):
        return self.R(r)

    @staticmethod
    def _cdf_unit(x):
        # 10x^2 - 20x^3 + 15x^4 - 4x^5 = 1 - (1 - x)^4 (1 + 4x); the second form
        # keeps relative precision where the CDF is close to 1.
        return np.where(x < 0.5, x * x * (10.0 + x * (-20.0 + x * (15.0 - 4.0 * x))),
                        1.0 - (1.0 - x) ** 4 * (1.0 + 4.0 * x))

    def cdf(self, r):
        x = np.clip(np.asarray(r, dtype=np.float64) / self.R_max, 0.0, 1.0)
        return self._cdf_unit(x)

    def cdf_plane(self, r):
        return self.cdf(r)  # compact support: truncation changes nothing

    def warp_plane(self, xi):
        return self.warp(xi)

    def warp(self, xi):
        xi = np.asarray(xi, dtype=np.float64)
        x = solve_monotone(self._cdf_unit, lambda x: 20.0 * x * (1.0 - x) ** 3, xi, 0.0, 1.0,
                           x0=np.sqrt(xi / 10.0))
        return _below_rm(x * self.R_max, self.rm)


@dataclass(frozen=True)
class BurleyLobe:
    """Christensen-Burley: R(r) = (e^{-r/d} + e^{-r/3d}) / (8 pi d r), truncated at 16 d."""

    d: float

    @property
    def rm(self) -> float:
        return BURLEY_RM_FACTOR * self.d

    @property
    def spec(self) -> str:
        return f"burley:d={self.d!r}"

    @staticmethod
    def _cdf_inf(x):
        # F(r) = 1 - e^{-x}/4 - 3 e^{-x/3}/4 with x = r/d, written with expm1
        # so that small radii keep their relative precision.
        return -0.25 * np.expm1(-x) - 0.75 * np.expm1(-x / 3.0)

    def R(self, d):
        # The 1/r singularity is clamped 200 decades below d, where no sample lands but
        # r = 0 itself would give inf/inf in f/p.
        d = np.maximum(np.asarray(d, dtype=np.float64), 1e-200 * self.d)
        return (np.exp(-d / self.d) + np.exp(-d / (3.0 * self.d))) / (8.0 * math.pi * self.d * d)

    def pdf_disk(self, r):
        r = np.asarray(r, dtype=np.float64)
        return np.where(r < self.rm, self.R(r) / self._cdf_inf(BURLEY_RM_FACTOR), 0.0)

    def cdf(self, r):
        x = np.clip(np.asarray(r, dtype=np.float64) / self.d, 0.0, BURLEY_RM_FACTOR)
        return self._cdf_inf(x) / self._cdf_inf(BURLEY_RM_FACTOR)

    def cdf_plane(self, r):
        return self._cdf_inf(np.asarray(r, dtype=np.float64) / self.d)

    def warp_plane(self, xi):
        xi = np.asarray(xi, dtype=np.float64)
        # 1 - F(x) >= 3/4 e^{-x/3} bounds the root by 3 log(3 / (4 (1 - xi))).
        hi = 3.0 * np.log(0.75 / np.maximum(1.0 - xi, 2.0**-60)) + 1.0
        x = solve_monotone(self._cdf_inf, lambda x: 0.25 * (np.exp(-x) + np.exp(-x / 3.0)), xi, 0.0, hi,
                           x0=2.0 * xi)
        return x * self.d

    def warp(self, xi):
        xi = np.asarray(xi, dtype=np.float64)
        target = xi * self._cdf_inf(BURLEY_RM_FACTOR)
        x = solve_monotone(self._cdf_inf, lambda x: 0.25 * (np.exp(-x) + np.exp(-x / 3.0)), target,
                           0.0, BURLEY_RM_FACTOR, x0=2.0 * target)
        return _below_rm(x * self.d, self.rm)
