"""Disk sampling of every lobe: chi-square goodness of fit and pdf/warp identities (SPEC §2).

The family of chi-square tests below has a false-positive rate of 1% in total
(Šidák over every test in this module); each catches a warp whose samples do
not follow pdf_disk, e.g. a Gaussian warp with the wrong Rm normalisation, a
cubic/Burley root finder that stops early, or r = R·xi instead of an inversion.

Power at the sizes used: the radial test draws 3e6 samples, at which a 1%
tilt of the density has non-centrality ~100 against a critical value of ~103
on ~61 degrees of freedom: power 0.99 (at the former 4e5 it was ~0.02). The
disk test (4e5 samples, 240 bins) catches a 5% angular tilt (non-centrality
~500). Both powers are shown by mutated densities below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from reference.probe import disk_offsets
from reference.lobes import BurleyLobe, CubicLobe, GaussianLobe
from reference.profile import SKIN_VARIANCES
from bssrdf_api.rng import rng_for
from metrics.sidak import sidak_level
from tests.chi2 import binned_probabilities, chi2_pvalue

LOBES = [GaussianLobe(v) for v in (1e-4, SKIN_VARIANCES[0], 1.0, 1e4)] + [CubicLobe(0.3), CubicLobe(5.0),
                                                                        BurleyLobe(0.02), BurleyLobe(1.0)]
CHI2_TESTS = 2 * len(LOBES)
ALPHA = sidak_level(0.01, CHI2_TESTS)
SAMPLES = 3_000_000      # radial test: power 0.99 against a 1% tilt (module docstring)
DISK_SAMPLES = 400_000   # disk test: power ~1 against a 5% angular tilt
RADIAL_BINS = 60
ANGULAR_BINS = 12


def rng_for_lobe(lobe, test: str) -> np.random.Generator:
    """Independent samples per lobe and test: the warps are scale-invariant, so shared seeds would
    give identical histograms for every size of a lobe type and fewer independent tests."""
    return rng_for(0, lobe.spec, test)


def radial_density(lobe):
    return lambda r: 2.0 * math.pi * r * float(lobe.pdf_disk(r))


def radial_edges(lobe):
    # Bins equal in r, plus a refined first bin so peaked lobes (Burley) are resolved.
    return np.unique(np.concatenate([np.linspace(0.0, lobe.rm, RADIAL_BINS + 1), [lobe.rm * 1e-3, lobe.rm * 1e-2]]))


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lobe: lobe.spec)
def test_radial_warp_follows_pdf(lobe):
    """The radii of `warp(xi)` are distributed as 2 pi r pdf_disk(r) (level: Šidák share of 1%)."""
    r = lobe.warp(rng_for_lobe(lobe, "radial").random(SAMPLES))
    edges = radial_edges(lobe)
    observed, _ = np.histogram(r, bins=edges)
    assert chi2_pvalue(observed, SAMPLES * binned_probabilities(radial_density(lobe), edges)) > ALPHA


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lobe: lobe.spec)
def test_disk_points_follow_pdf(lobe):
    """Disk points on an (r, phi) grid follow pdf_disk(r) r dr dphi (level: Šidák share of 1%)."""
    u = rng_for_lobe(lobe, "disk").random((DISK_SAMPLES, 2))
    xy = disk_offsets(lobe.warp(u[:, 0]), 2.0 * np.pi * u[:, 1])
    r, phi = np.hypot(xy[:, 0], xy[:, 1]), np.mod(np.arctan2(xy[:, 1], xy[:, 0]), 2.0 * np.pi)
    r_edges = np.linspace(0.0, lobe.rm, 21)
    phi_edges = np.linspace(0.0, 2.0 * np.pi, ANGULAR_BINS + 1)
    observed, _, _ = np.histogram2d(r, phi, bins=[r_edges, phi_edges])
    radial = binned_probabilities(radial_density(lobe), r_edges)
    expected = DISK_SAMPLES * np.outer(radial, np.diff(phi_edges) / (2.0 * np.pi))
    assert chi2_pvalue(observed, expected) > ALPHA


def test_chi2_rejects_a_pdf_off_by_one_percent():
    """Power: a density tilted by ±1% across the disk is rejected at the same level and size.

    The tilt (1 + 0.01 (2 F(r) - 1)) changes the shape, not the mass; with the
    radial test's 3e6 samples the non-centrality is ~100: power 0.99.
    """
    lobe = GaussianLobe(0.01)
    samples = SAMPLES
    r = lobe.warp(np.random.default_rng(3).random(samples))
    edges = radial_edges(lobe)
    observed, _ = np.histogram(r, bins=edges)
    tilted = lambda x: radial_density(lobe)(x) * (1.0 + 0.01 * (2.0 * float(lobe.cdf(x)) - 1.0))
    expected = samples * binned_probabilities(tilted, edges)
    assert chi2_pvalue(observed, expected) < ALPHA


def test_disk_chi2_rejects_an_angle_tilted_by_five_percent():
    """Power of the disk test at its size: angles drawn from (1 + 0.05 cos phi) / 2 pi are rejected."""
    lobe = GaussianLobe(0.01)
    u = np.random.default_rng(4).random((DISK_SAMPLES, 2))
    phi = np.linspace(0.0, 2.0 * np.pi, 4097)
    cdf = (phi + 0.05 * np.sin(phi)) / (2.0 * np.pi)
    r, angle = lobe.warp(u[:, 0]), np.interp(u[:, 1], cdf, phi)
    r_edges = np.linspace(0.0, lobe.rm, 21)
    phi_edges = np.linspace(0.0, 2.0 * np.pi, ANGULAR_BINS + 1)
    observed, _, _ = np.histogram2d(r, angle, bins=[r_edges, phi_edges])
    radial = binned_probabilities(radial_density(lobe), r_edges)
    expected = DISK_SAMPLES * np.outer(radial, np.diff(phi_edges) / (2.0 * np.pi))
    assert chi2_pvalue(observed, expected) < ALPHA


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lobe: lobe.spec)
def test_pdf_disk_integrates_to_one(lobe):
    total = binned_probabilities(radial_density(lobe), radial_edges(lobe)).sum()
    assert total == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lobe: lobe.spec)
def test_lobe_integrates_to_one_over_the_plane(lobe):
    """R(d) is an area density on the untruncated plane (SPEC §2)."""
    upper = lobe.rm if isinstance(lobe, CubicLobe) else np.inf
    total = integrate.quad(lambda r: 2.0 * math.pi * r * float(lobe.R(r)), 0.0, upper, limit=400, epsabs=1e-13)[0]
    assert total == pytest.approx(1.0, abs=1e-8)


XI = np.concatenate([[0.0, 2.0**-1074, 1e-300, 1e-16, 1e-8], np.linspace(0.0, 1.0, 10_001)[1:-1],
                     [1.0 - 1e-12, 1.0 - 2.0**-52, 1.0 - 2.0**-53]])


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lobe: lobe.spec)
def test_cdf_inverts_warp(lobe):
    """CDF(warp(xi)) = xi to 1e-12 on a grid that includes 0 and 1 - 2^-53."""
    np.testing.assert_allclose(lobe.cdf(lobe.warp(XI)), XI, rtol=0, atol=1e-12)


@pytest.mark.parametrize("make", [GaussianLobe, CubicLobe, BurleyLobe], ids=["gaussian", "cubic", "burley"])
@pytest.mark.parametrize("size", [1e-12, 1e-6, 1.0, 1e3, 1e6])
def test_warp_is_finite_inside_the_disk(make, size):
    """Warps stay finite and in [0, Rm) from v = 1e-12 to 1e6 (and radii alike)."""
    lobe = make(size)
    r = lobe.warp(XI)
    assert np.all(np.isfinite(r)) and np.all(r >= 0) and np.all(r < lobe.rm)
    np.testing.assert_allclose(lobe.cdf(r), XI, rtol=0, atol=1e-12)
