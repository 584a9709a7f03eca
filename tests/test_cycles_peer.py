"""Our model of Cycles 5.0's disk sampling (`cycles-5.0`, reference/peers.py and impl_numpy/peer_cycles50.py)
and the same with its radial densities replaced by area densities (`cycles-5.0-area`), against a closed
form of what the shipped estimator converges to on the 0.25 mm slab (docs/cycles.md).

At P = (1.5, 0, 0) on the slab's front face the back face is lit over the whole probe disk, only the
N probes reach it (weight 1 / pi_N), and Cycles' weight K(d) / K(rho) with K(r) = 2 pi r R(r) makes
its expectation (1/F) int_0^sqrt(Rm^2 - t^2) 2 pi d R(d) drho, d = sqrt(rho^2 + t^2), against the
exact (1/F) int 2 pi rho R(d) drho: a ratio of 1.7000 for Radius 1 (Scale 1).

With coloured radii (Blender's default Radius 1/0.2/0.1) the area model is still biased (its channel
pdf keeps the lobes whose probe sphere cannot hold the hit); `cycles-5.0-area-cut` is unbiased.

Each check is a z test at |z| < 4 (two-sided false-positive rate 6e-5 per check, 14 checks: 9e-4;
the estimates are normal at these sample counts, their samples bounded). Power: the shipped model is
the area model with one step mutated, and the area check rejects it at z > 100; the ratio check
rejects a model 1% off (z ~ 8 at 400 000 samples).

Cycles' one-of-four resampling shows in the variance (both implementations; the sum of the kept hits,
the mutation, fails it), and the fast path's compiled kernels equal the reference's (deterministic).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene
from impl_numpy import peer_cycles, peer_cycles50, render as fast
from reference import peers as reference_peers
from reference import render as ref
from reference.exact import exact_value
from reference.peers import area_kernel, cycles_kernel
from reference.profile import parse_profile
from reference.strategy import Strategy

SPEC = "cycles-burley:color=0.8,radius=1,scale=1"
POINT = (1.5, 0.0, 0.0)


def radial_ratio(d: float, t: float) -> float:
    """The shipped estimator's expectation over the exact value on a fully lit back face at depth t."""
    R = lambda r: (math.exp(-r / d) + math.exp(-r / (3 * d))) / (8 * math.pi * d * r)
    top = math.sqrt((16 * d) ** 2 - t * t)
    shipped = integrate.quad(lambda p: math.hypot(p, t) * R(math.hypot(p, t)), 0, top, limit=200)[0]
    exact = integrate.quad(lambda p: p * R(math.hypot(p, t)), 0, top, limit=200)[0]
    return shipped / exact


@pytest.mark.parametrize("impl", [ref, fast], ids=["reference", "embree"])
@pytest.mark.parametrize("peer, expected", [("cycles-5.0", None), ("cycles-5.0-area", 1.0)])
def test_the_model_converges_to_the_closed_form(impl, peer, expected):
    scene, profile = load_scene("slab"), parse_profile(SPEC)
    want = radial_ratio(1 / (4 * math.pi), 0.25) if expected is None else expected
    exact = exact_value(scene, profile, POINT)[0]
    est = impl.estimate_point(scene, profile, Strategy.parse(peer), POINT, 400_000, 11)
    z = (est.value[0] / exact - want) / (est.stderr[0] / exact)
    assert abs(z) < 4, (peer, est.value[0] / exact, want)


def test_the_closed_form_is_the_measured_ratio():
    """The ratio docs/cycles.md quotes for the slab (Radius 1)."""
    assert radial_ratio(1 / (4 * math.pi), 0.25) == pytest.approx(1.7000, abs=5e-5)


@pytest.mark.parametrize("peer", ["cycles-5.0", "cycles-5.0-area"])
def test_the_model_needs_a_cycles_profile(peer):
    with pytest.raises(InputError, match="skin"):
        ref.estimate_point(load_scene("slab"), parse_profile("skin"), Strategy.parse(peer), POINT, 16, 0)


@pytest.mark.parametrize("impl", [ref, fast], ids=["reference", "embree"])
def test_with_coloured_radii_only_the_cut_makes_it_unbiased(impl):
    """At (0.5, 0, 0) on the slab, red (Rm 1.27) and green (Rm 0.255): cycles-5.0-area is off by more than
    8 standard errors in R (14-21 at 800 000 samples, 4 seeds x both implementations: the resampling's
    variance needs them), cycles-5.0-area-cut within 4 in R and G."""
    scene, profile = load_scene("slab"), parse_profile("cycles-burley:color=0.8,radius=1:0.2:0.1,scale=1")
    point = (0.5, 0.0, 0.0)
    exact = exact_value(scene, profile, point)
    area = impl.estimate_point(scene, profile, Strategy.parse("cycles-5.0-area"), point, 800_000, 3)
    cut = impl.estimate_point(scene, profile, Strategy.parse("cycles-5.0-area-cut"), point, 200_000, 3)
    assert (exact[0] - area.value[0]) / area.stderr[0] > 8
    assert np.all(np.abs(cut.value[:2] - exact[:2]) < 4 * cut.stderr[:2])


@pytest.mark.parametrize("spec", ["cycles-burley:color=0.8,radius=1:0.2:0.1,scale=1", "skin", "gaussian:v=0.01",
                                  "cubic:R=0.5"])
@pytest.mark.parametrize("kernel", [cycles_kernel, area_kernel], ids=["shipped", "area"])
def test_the_compiled_kernels_are_the_reference_kernels(spec, kernel):
    """The fast path's compiled ``bssrdf_eval`` / ``bssrdf_pdf`` (impl_numpy/peer_cycles.py) equal
    `reference.peers`' on radii from 0 to past every Rm (a deterministic check: to 1e-12 relative)."""
    profile = parse_profile(spec)
    r = np.concatenate([[0.0], np.geomspace(1e-9, 1.2 * profile.rm_max, 4000)])
    value, pdf = peer_cycles.eval_kernels(*peer_cycles.lobe_kernels(profile, kernel), r)
    for k, lobe in enumerate(profile.lobes):
        want_value, want_pdf = kernel(lobe, r)
        np.testing.assert_allclose(value[:, k], want_value, rtol=1e-12, atol=0)
        np.testing.assert_allclose(pdf[:, k], want_pdf, rtol=1e-12, atol=0)


def _sum_of_kept_hits(impl, monkeypatch, profile):
    """`cycles-5.0` with the resampling mutated away: the sum of the <= 4 kept hits (same expectation)."""
    if impl is fast:
        monkeypatch.setattr(peer_cycles50.SHIPPED, "resample", None, raising=False)
    else:
        monkeypatch.setattr(reference_peers, "cycles_50", lambda *a: reference_peers.cycles_28(
            *a, q=reference_peers.cycles_channel_pmf(profile)))


@pytest.mark.parametrize("impl", [ref, fast], ids=["reference", "embree"])
def test_one_kept_hit_is_resampled_and_lit(impl, monkeypatch):
    """Cycles 5.0 lights one of its kept hits, chosen by weight (subsurface_disk.h), not their sum: at
    POINT of the slab lit from behind, the N probe crosses the unlit front face and the lit back face,
    and the per-sample variance is 4.13-4.21 times the sum's (6 seeds x both implementations, 100 000
    samples each); the test wants more than 3 (the sum itself, the mutation, gives 1) and the same
    expectation (z < 4, two-sided false-positive rate 6e-5)."""
    scene, profile = load_scene("slab"), parse_profile(SPEC)
    one = impl.estimate_point(scene, profile, Strategy.parse("cycles-5.0"), POINT, 100_000, 5)
    _sum_of_kept_hits(impl, monkeypatch, profile)
    both = impl.estimate_point(scene, profile, Strategy.parse("cycles-5.0"), POINT, 100_000, 5)
    assert (one.stderr[0] / both.stderr[0]) ** 2 > 3
    assert abs(one.value[0] - both.value[0]) < 4 * math.hypot(one.stderr[0], both.stderr[0])


def test_a_hit_embree_puts_on_p_weighs_as_its_true_position():
    """A probe of disk radius 1.6e-8 mm along N hits the plane r from P, but Embree's float32 hit can fall
    on P itself (x - P = 0): the area model's eval R(|x - P|) then had R(0) and gave 1e190 on a plane
    (suite cycles, seed 5). The distance is taken from the probe (r across its axis, exact), so that hit
    weighs what the one at its true position does."""
    from impl_numpy.peer_probes import PeerProbes
    from reference.peers import cycles_channel_pmf

    profile = parse_profile("cycles-burley:color=0.8,radius=1,scale=1")
    r = 1.6e-8
    probes = PeerProbes(frames=np.eye(3)[[2, 0, 1]][None].copy(), axis_index=np.array([0]), r=np.array([r]),
                        start=np.zeros((1, 3)), direction=np.array([[0.0, 0.0, -1.0]]), length=np.ones(1),
                        alive=np.ones(1, bool))

    def weight(offset):
        evals, density = peer_cycles.weigh(profile, probes, np.array([0]), np.array([offset]), np.array([[0.0, 0.0, 1.0]]),
                                           pmf=cycles_channel_pmf(profile), kernel=area_kernel)
        return evals[0, 0] / density[0]

    assert math.isfinite(weight([0.0, 0.0, 0.0]))
    assert weight([0.0, 0.0, 0.0]) == pytest.approx(weight([r, 0.0, 0.0]), rel=1e-12)
