"""The peer strategies on Embree (impl_numpy/peers.py) against the reference peers and the exact value.

Two implementations of the same published formulas (reference/peers.py in
float64 on analytic shapes, impl_numpy/peer_*.py on Embree meshes) must agree
in expectation; on one Gaussian every peer is unbiased by construction, and
the deviations docs/peers.md measures on the reference must show on Embree too.

Every check is a per-channel z test at one shared bound, Šidák-corrected over
all of them (TESTS below): family-wise false-positive rate 1%.
A peer that falls back to a SPEC strategy fails the detections; a wrong pdf,
axis weight, lobe choice or hit weight of a few percent fails the agreements.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from impl_numpy.peers import PEER_MODULES
from impl_numpy.probes import sample_probes
from impl_numpy.render import estimate_point as embree_point, render as embree_render
from reference.exact import exact_value
from reference.profile import parse_profile
from reference.render import estimate_point as reference_point
from reference.strategy import PEERS, Strategy
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene, parse_scene
from metrics.sidak import sidak_z

SAMPLES = 100_000
DETECTION_SAMPLES = 200_000
POINTS = {"plane": (0.05, 0.1, 0.0), "sphere": (0.6, 0.0, 0.8), "corner": (0.5, 0.1, 0.2), "slab": (0.5, 0.0, 0.0)}
PROFILES = ("gaussian:v=0.01", "skin")
AGREEMENTS = [(peer, scene, profile) for peer in PEERS for scene in POINTS for profile in PROFILES]
EXACT = [(peer, scene) for peer in PEERS for scene in POINTS]
DETECTIONS = 3
TESTS = 3 * (len(AGREEMENTS) + len(EXACT) + DETECTIONS)  # three channels each
Z_BOUND = sidak_z(0.01, TESTS)


def slab(thickness):
    """The slab scene with its box `thickness` mm thick: min [-3, -3, -t], max [3, 3, 0]."""
    base = load_scene("slab").canonical
    return parse_scene({**base, "object": {"shape": "box", "min": [-3.0, -3.0, -thickness], "max": [3.0, 3.0, 0.0]}})


@lru_cache(maxsize=None)
def embree(peer, scene_name, profile_spec, samples=SAMPLES):
    est = embree_point(load_scene(scene_name), parse_profile(profile_spec), Strategy.parse(peer),
                       POINTS[scene_name], samples, 3)
    assert np.all(np.isfinite(est.value)) and np.all(est.stderr > 0)
    return est


@pytest.mark.parametrize("peer, scene_name, profile_spec", AGREEMENTS)
def test_embree_peer_agrees_with_the_reference_peer(peer, scene_name, profile_spec):
    """Two-sample z test, embree vs reference, same strategy (FPR: 1% over TESTS)."""
    emb = embree(peer, scene_name, profile_spec)
    ref = reference_point(load_scene(scene_name), parse_profile(profile_spec), Strategy.parse(peer),
                          POINTS[scene_name], SAMPLES, 4)
    z = (emb.value - ref.value) / np.hypot(emb.stderr, ref.stderr)
    assert np.all(np.abs(z) < Z_BOUND), z


@pytest.mark.parametrize("peer, scene_name", EXACT)
def test_embree_peer_is_unbiased_on_one_gaussian(peer, scene_name):
    """One lobe per channel, all equal: the cuts and truncations coincide with f's support
    (FPR: 1% over TESTS). Catches a pdf, weight or hit count that is off by itself."""
    profile = parse_profile("gaussian:v=0.01")
    est = embree(peer, scene_name, "gaussian:v=0.01")
    z = (est.value - exact_value(load_scene(scene_name), profile, POINTS[scene_name])) / est.stderr
    assert np.all(np.abs(z) < Z_BOUND), z


def bias_z(scene, profile_spec, peer, point):
    profile = parse_profile(profile_spec)
    est = embree_point(scene, profile, Strategy.parse(peer), point, DETECTION_SAMPLES, 5)
    return (est.value - exact_value(scene, profile, point)) / est.stderr


def test_cycles_burley_radial_pdf_is_brighter_on_a_sphere():
    """Cycles' radial Burley pdf and eval weigh a hit by |x-P| / r_a >= 1: about +2% at d/R = 0.05,
    z ~ 8 at 200k samples (FPR: 1% over TESTS)."""
    assert np.all(bias_z(load_scene("sphere"), "burley:d=0.05", "cycles-2.8", (0.6, 0.0, 0.8)) > Z_BOUND)


@pytest.mark.parametrize("peer, thickness", [("cycles-2.8", 1.0), ("pbrt-v3", 2.0)])
def test_missing_cut_darkens_translucency_with_skin(peer, thickness):
    """Lobes that cannot reach the back face still add their pdf: Cycles -15..-43% through
    1 mm, pbrt-v3 -6..-14% through 2 mm of skin (FPR: 1% over TESTS)."""
    assert np.all(bias_z(slab(thickness), "skin", peer, (0.5, 0.0, 0.0)) < -Z_BOUND)


def crop(name, pixels=8):
    return load_scene(name).with_resolution((pixels, pixels))


@pytest.mark.parametrize("peer", PEERS)
def test_render_with_a_peer_gives_a_finite_image(peer):
    result = embree_render(crop("corner"), parse_profile("skin"), Strategy.parse(peer), 16, 0, threads=1)
    seen = result.mask
    assert seen.any() and np.all(np.isfinite(result.mean)) and np.all(np.isfinite(result.var[seen]))
    assert np.all(result.mean >= 0) and result.mean[seen].max() > 0 and np.all(result.mean[~seen] == 0)


@pytest.mark.parametrize("entry", ["point", "render"])
def test_appleseed_refuses_non_gaussian_lobes(entry):
    profile, strategy = parse_profile("cubic:R=0.3"), Strategy.parse("appleseed")
    with pytest.raises(InputError, match="Gaussian"):
        if entry == "point":
            embree_point(load_scene("plane"), profile, strategy, (0.0, 0.0, 0.0), 16, 0)
        else:
            embree_render(crop("plane"), profile, strategy, 4, 0, threads=1)


def test_a_peer_never_runs_as_a_spec_strategy():
    """The SPEC probe sampler refuses a peer (they share axis/lobe/hits fields with mis-pbrt/mis/all)."""
    frames = np.eye(3)[None]
    with pytest.raises(ValueError, match="peer"):
        sample_probes(parse_profile("skin"), Strategy.parse("pbrt-v3"), np.zeros((1, 3)), frames, np.zeros((1, 4)))


@pytest.mark.parametrize("peer", PEERS)
def test_a_pdf_wrong_by_2_percent_is_caught(peer, monkeypatch):
    """The exact-value check must reject a peer whose density is 2% too large: z ~ -4..-8 per
    scene at 100k samples, about -11 for the four combined (Stouffer) against a bound of ~3.9
    (power ~1)."""
    module = PEER_MODULES[peer]
    right = module.weigh
    monkeypatch.setattr(module, "weigh", lambda *a: (lambda f, p: (f, 1.02 * p))(*right(*a)))
    profile = parse_profile("gaussian:v=0.01")
    z = []
    for scene_name, point in POINTS.items():
        scene = load_scene(scene_name)
        est = embree_point(scene, profile, Strategy.parse(peer), point, SAMPLES, 3)
        z.append((est.value - exact_value(scene, profile, point)) / est.stderr)
    assert np.all(np.sum(z, axis=0) / np.sqrt(len(z)) < -Z_BOUND), z
