"""The integrand and the area densities of finding a surface point x (SPEC §3).

    p(x)   = sum_a pi_a |a . n(x)| sum_k q_k pdf_disk_k(r_a(x)) 1[|x - P| < Rm_k]
    p_k(x) = q_k sum_a pi_a |a . n(x)| pdf_disk_k(r_a(x)) 1[|x - P| < Rm_k]
    r_a(x) = |(x - P) - ((x - P) . a) a|

Every lobe's disk density is its profile renormalised on the disk,
``pdf_disk_k(r) = c_k R_k(r)`` for r < Rm_k (SPEC §2 table), so one call of
``R_k`` on ``(d, r_N, r_T, r_B)`` gives both the lobe's share of R_c(d) and
of p(x): weight MIS costs one profile evaluation per lobe, not four.
"""

from __future__ import annotations

import numpy as np

from reference.lobes import GaussianLobe


def axis_geometry(frames: np.ndarray, offset: np.ndarray, n: np.ndarray):
    """Distance d = |x - P|, axis distances r_a (h, 3) and |a . n| (h, 3) for a = N, T, B.

    `frames` (h, 3, 3) holds the rows N, T, B; `offset` is x - P; `n` the normal at x.
    """
    along = np.einsum("hij,hj->hi", frames, offset)
    d2 = np.einsum("hi,hi->h", along, along)
    r = np.sqrt(np.maximum(d2[:, None] - along * along, 0.0))
    cos = np.abs(np.einsum("hij,hj->hi", frames, n))
    return np.sqrt(d2), r, cos


def disk_constant(lobe) -> float:
    """c_k with pdf_disk_k(r) = c_k R_k(r) on [0, Rm_k)."""
    x = 0.5 * lobe.rm
    return float(lobe.pdf_disk(x) / lobe.R(x))


def _lobe_values(lobe, d, r_used, axis_cos):
    """R_k(d) 1[d < Rm_k] (h,) and sum_a pi_a |a . n| R_k(r_a) 1[d < Rm_k] (h,)."""
    values = lobe.R(np.concatenate([d[:, None], r_used], axis=1)) * (d < lobe.rm)[:, None]
    return values[:, 0], np.einsum("hu,hu->h", values[:, 1:], axis_cos)


def _gaussian_mis_terms(profile, d, r_used, axis_cos):
    """`mis_terms` for a profile of Gaussian lobes only: every lobe in one array, one exp call.

    R_k(x) = exp(-x^2 / 2 v_k) / (2 pi v_k) (SPEC §2), as `GaussianLobe.R`;
    the per-lobe loop costs ~70 numpy calls per batch, this one ~10.
    """
    v = np.array([lobe.v for lobe in profile.lobes])
    radii = np.concatenate([d[:, None], r_used], axis=1)                       # (h, 1 + u)
    values = np.exp(radii[:, :, None] ** 2 * (-0.5 / v))                       # (h, 1 + u, K)
    values *= (d[:, None] < profile.rm)[:, None, :] * (1.0 / (2.0 * np.pi * v))
    disk = profile.lobe_pmf * np.array([disk_constant(lobe) for lobe in profile.lobes])
    f = values[:, 0, :] @ profile.weights
    p = np.einsum("huk,hu->hk", values[:, 1:, :], axis_cos) @ disk
    return f, p


def _axes(axis_pmf, r, cos):
    used = np.nonzero(axis_pmf > 0)[0]
    return r[:, used], cos[:, used] * axis_pmf[used]


def mis_terms(profile, axis_pmf, d, r, cos):
    """Weight MIS: R_c(d) (h, 3) and p(x) (h,), every lobe at every hit."""
    r_used, axis_cos = _axes(axis_pmf, r, cos)
    if all(isinstance(lobe, GaussianLobe) for lobe in profile.lobes):
        return _gaussian_mis_terms(profile, d, r_used, axis_cos)
    q = profile.lobe_pmf
    f = np.zeros((len(d), 3))
    p = np.zeros(len(d))
    for k, lobe in enumerate(profile.lobes):
        value, term = _lobe_values(lobe, d, r_used, axis_cos)
        f += value[:, None] * profile.weights[k]
        p += (q[k] * disk_constant(lobe)) * term
    return f, p


def single_terms(profile, axis_pmf, lobe_index, d, r, cos):
    """No weight MIS: w[k, c] R_k(d) 1[d < Rm_k] (h, 3) and p_k(x) (h,) for each hit's chosen lobe k."""
    r_used, axis_cos = _axes(axis_pmf, r, cos)
    q = profile.lobe_pmf
    f = np.zeros((len(d), 3))
    p = np.zeros(len(d))
    for k, lobe in enumerate(profile.lobes):
        chosen = np.nonzero(lobe_index == k)[0]
        if chosen.size:
            value, term = _lobe_values(lobe, d[chosen], r_used[chosen], axis_cos[chosen])
            f[chosen] = value[:, None] * profile.weights[k]
            p[chosen] = (q[k] * disk_constant(lobe)) * term
    return f, p


def uniform_disk_pdf(rm_max: float, cos_normal: np.ndarray) -> np.ndarray:
    """The baseline's density |N . n(x)| / (pi Rm^2)."""
    return cos_normal / (np.pi * rm_max * rm_max)
