"""Peer strategies (issue 8): unbiased where their construction says so, and their known
deviations detected where it says not.

Agreement checks share a Šidák-corrected z bound (1% family-wise false-positive
rate); each detection check asserts |z| beyond the same bound, in the predicted
direction. On a single Gaussian the three peers are unbiased by construction
(their cuts and truncations coincide with f's support); the missing
1[|x-P| < Rm] cut only bites with several lobes, Cycles' radial Burley pdf only
off the plane.
"""

from __future__ import annotations

import numpy as np
import pytest

from reference.exact import exact_value
from reference.profile import parse_profile
from reference.render import estimate_point
from reference.strategy import PEERS, Strategy
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene, parse_scene
from metrics.sidak import sidak_z

SAMPLES = 100_000
AGREEMENT = [("plane", (0.05, 0.1, 0.0)), ("sphere", (0.6, 0.0, 0.8)), ("corner", (0.5, 0.1, 0.2))]
DETECTIONS = 3  # the three bias checks below
Z_BOUND = sidak_z(0.01, 3 * (len(PEERS) * len(AGREEMENT) + DETECTIONS))


def z_score(scene, profile_spec, peer, point, seed=21):
    profile = parse_profile(profile_spec)
    est = estimate_point(scene, profile, Strategy.parse(peer), point, SAMPLES, seed)
    assert np.all(np.isfinite(est.value))
    return (est.value - exact_value(scene, profile, point)) / est.stderr


def slab(thickness):
    base = load_scene("slab").canonical
    return parse_scene({**base, "object": {"shape": "box", "min": [-3.0, -3.0, -thickness], "max": [3.0, 3.0, 0.0]}})


@pytest.mark.parametrize("peer", PEERS)
@pytest.mark.parametrize("scene_name, point", AGREEMENT)
def test_peers_are_unbiased_on_one_gaussian(peer, scene_name, point):
    assert np.all(np.abs(z_score(load_scene(scene_name), "gaussian:v=0.01", peer, point)) < Z_BOUND)


def test_cycles_burley_radial_pdf_is_brighter_on_a_sphere():
    """The radial Burley pdf and eval weigh each hit by |x-P| / r_a >= 1: +2% at d/R = 0.05."""
    assert np.all(z_score(load_scene("sphere"), "burley:d=0.05", "cycles-2.8", (0.6, 0.0, 0.8)) > Z_BOUND)


@pytest.mark.parametrize("peer, thickness", [("cycles-2.8", 1.0), ("pbrt-v3", 2.0)])
def test_missing_cut_darkens_translucency_with_skin(peer, thickness):
    """Lobes that cannot reach the back face still add their pdf: Cycles -15..-43% through
    1 mm, pbrt-v3 (per-channel r_max) -6..-14% through 2 mm of skin."""
    assert np.all(z_score(slab(thickness), "skin", peer, (0.5, 0.0, 0.0)) < -Z_BOUND)


def test_appleseed_refuses_non_gaussian_lobes():
    with pytest.raises(InputError, match="Gaussian"):
        estimate_point(load_scene("plane"), parse_profile("cubic:R=0.3"), Strategy.parse("appleseed"),
                       (0.0, 0.0, 0.0), 16, 0)
