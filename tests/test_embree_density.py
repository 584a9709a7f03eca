"""impl_numpy's integrand and densities against SPEC §3 written out with the reference's lobe math.

Deterministic: random hit geometry, compared to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from impl_numpy import density
from reference.profile import parse_profile

PROFILES = ("skin", "gaussian:v=0.01", "cubic:R=0.3", "burley:d=0.02")
PMFS = (np.array([1.0, 0.0, 0.0]), np.array([1 / 3, 1 / 3, 1 / 3]), np.array([0.5, 0.25, 0.25]))


def _geometry(profile, h=2000, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 1.1 * profile.rm_max, h)
    r = rng.uniform(0.0, 1.0, (h, 3)) * d[:, None]
    return d, r, rng.uniform(0.0, 1.0, (h, 3))


def _spec_pdf(profile, pmf, d, r, cos, lobes):
    """p(x) restricted to `lobes`: sum_a pi_a |a.n| sum_k q_k pdf_disk_k(r_a) 1[d < Rm_k] (SPEC §3)."""
    p = np.zeros(len(d))
    for k in lobes:
        lobe = profile.lobes[k]
        for a in range(3):
            p += profile.lobe_pmf[k] * pmf[a] * cos[:, a] * lobe.pdf_disk(r[:, a]) * (d < lobe.rm)
    return p


@pytest.mark.parametrize("spec", PROFILES)
@pytest.mark.parametrize("pmf", PMFS, ids=["normal", "mis-uniform", "mis-pbrt"])
def test_weight_mis_terms_are_spec_section_3(spec, pmf):
    profile = parse_profile(spec)
    d, r, cos = _geometry(profile)
    f, p = density.mis_terms(profile, pmf, d, r, cos)
    np.testing.assert_allclose(f, profile.Rd(d), rtol=1e-12, atol=0)
    np.testing.assert_allclose(p, _spec_pdf(profile, pmf, d, r, cos, range(len(profile.lobes))), rtol=1e-12, atol=0)


@pytest.mark.parametrize("spec", PROFILES)
def test_single_lobe_terms_are_spec_section_3(spec):
    profile = parse_profile(spec)
    pmf = PMFS[1]
    d, r, cos = _geometry(profile, seed=1)
    k = np.random.default_rng(2).integers(len(profile.lobes), size=len(d))
    f, p = density.single_terms(profile, pmf, k, d, r, cos)
    for j, lobe in enumerate(profile.lobes):
        mine = k == j
        expected_f = (np.where(d < lobe.rm, lobe.R(d), 0.0)[:, None] * profile.weights[j])[mine]
        np.testing.assert_allclose(f[mine], expected_f, rtol=1e-12, atol=0)
        expected_p = _spec_pdf(profile, pmf, d[mine], r[mine], cos[mine], [j])
        np.testing.assert_allclose(p[mine], expected_p, rtol=1e-12, atol=0)
