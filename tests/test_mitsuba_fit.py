"""Profile fitting: the half-plane basis and the NNLS recovery of a known sum of Gaussians."""

import math

import numpy as np
import pytest
from scipy import integrate

from impl_mitsuba.esf import halfplane_integral
from impl_mitsuba.fit import fit_esf, profile_toml, variance_ladder
from reference.profile import parse_profile


@pytest.mark.parametrize("x", [-0.35, -0.2, -0.05, -0.001, 0.0, 0.03, 0.3])
def test_halfplane_integral_matches_adaptive_quadrature(x):
    """H(x) of the truncated lobe against scipy's adaptive quad of SPEC §4's polar form, to 1e-10.

    Deterministic. Catches a wrong arccos arc, a missing truncation at Rm, or a
    lit/shadow side swapped (H(x) + H(-x) must be the truncated total).
    """
    v = 0.01
    rm = math.sqrt(12.46 * v)
    a = abs(x)

    def shadow_side(rho):
        return math.exp(-rho * rho / (2 * v)) / (2 * math.pi * v) * rho * 2 * math.acos(min(a / rho, 1.0))

    s, _ = integrate.quad(shadow_side, a, rm, epsabs=1e-15, epsrel=1e-13, limit=200)
    total = -math.expm1(-rm * rm / (2 * v))
    expected = total - s if x >= 0 else s
    assert halfplane_integral(v, x) == pytest.approx(expected, rel=1e-10, abs=1e-15)


def _synthetic(noise, seed=0):
    x = np.linspace(-1.5, 1.5, 256)
    ladder = variance_ladder(1e-4, 0.1)
    true = np.zeros((len(ladder), 3))
    true[2] = [0.2, 0.3, 0.4]
    true[6] = [0.5, 0.2, 0.0]
    from impl_mitsuba.esf import esf_basis
    clean = esf_basis(ladder, x) @ true
    rng = np.random.default_rng(seed)
    sigma = np.full_like(clean, noise if noise else 1.0)
    return x, clean + noise * rng.standard_normal(clean.shape), sigma, ladder, true


def test_fit_recovers_known_sum_of_gaussians_exactly_without_noise():
    """Noise-free ESF of two ladder lobes: NNLS returns their weights (1e-6) and nothing else.

    Deterministic. Catches a basis that differs from the one the data were made
    with, or a per-channel mix-up.
    """
    x, data, sigma, ladder, true = _synthetic(0.0)
    fit = fit_esf(x, data, sigma, ladder)
    np.testing.assert_allclose(fit.weights, true, atol=1e-6)


def test_fit_with_noise_is_within_noise_and_keeps_total_weight():
    """With Gaussian noise sigma = 1e-3: chi^2/dof within [0.75, 1.25] and total weights within 1%.

    Fixed seed; chi^2 with ~250 dof leaves [0.75, 1.25] with probability < 1e-3.
    Catches weights that do not reproduce the data (wrong weighting by 1/sigma).
    """
    x, data, sigma, ladder, true = _synthetic(1e-3)
    fit = fit_esf(x, data, sigma, ladder)
    assert np.all((fit.chi2_per_dof > 0.75) & (fit.chi2_per_dof < 1.25)), fit.chi2_per_dof
    np.testing.assert_allclose(fit.weights.sum(axis=0), true.sum(axis=0), rtol=1e-2)


def test_fitted_profile_toml_parses_back(tmp_path):
    """The written TOML is a profile `parse_profile` accepts, with the fitted weights."""
    x, data, sigma, ladder, true = _synthetic(0.0)
    fit = fit_esf(x, data, sigma, ladder)
    path = tmp_path / "fit.toml"
    path.write_text(profile_toml(fit, "synthetic", ["a comment"]))
    profile = parse_profile(path)
    assert [lobe.v for lobe in profile.lobes] == pytest.approx([ladder[2], ladder[6]])
    np.testing.assert_allclose(profile.weights, true[[2, 6]], atol=1e-6)
