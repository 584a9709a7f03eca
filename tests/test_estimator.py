"""The reference estimator against the exact values (SPEC §3, §4).

Every unbiased strategy, on every scene family, must land within a
Šidák-corrected z bound of the exact value: the whole family of comparisons
has a false-positive rate of 1% (z on 40 000 samples of bounded weights: the
CLT holds; axis `normal` is tested only where its variance is finite).

Power, shown by the mutants of tests/mutations.py at the same sample count
and bound (|z| bound 4.3): |a.n| dropped from the density (|z| ~ 300), the
axis MIS weight at 1/3 for mis-pbrt (68), the |x - P| < Rm_k cut missing on
skin through the slab (11), a hit counted twice through the thin slab (100),
the lobe pmf 2% too large on the plane (5.7: power ~0.9 at this size).
`test_each_mutant_is_caught` asserts each.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from reference.exact import exact_value
from reference.profile import parse_profile
from reference.render import estimate_point
from reference.strategy import AXIS_PMFS, HIT_MODES, LOBE_MODES, Strategy
from bssrdf_api.scene import load_scene
from metrics.sidak import sidak_z
from tests import mutations

SAMPLES = 40_000
PROBE_STRATEGIES = [Strategy(a, l, h) for a, l, h in itertools.product(AXIS_PMFS, LOBE_MODES, HIT_MODES)]
ALL_STRATEGIES = PROBE_STRATEGIES + [Strategy.uniform_disk()]

# (scene, point, profile, whether axis `normal` reaches every face within Rm of P)
CASES = [
    ("plane", (0.05, 0.1, 0.0), "gaussian:v=0.01", True),
    ("plane", (-0.2, 0.3, 0.0), "skin", True),
    ("sphere", (0.6, 0.0, 0.8), "gaussian:v=0.01", True),
    ("sphere", (-0.8, 0.0, 0.6), "gaussian:v=0.01", True),  # on the terminator
    ("sphere", (0.0, 0.6, 0.8), "burley:d=0.02", True),
    ("corner", (0.5, 0.1, 0.2), "gaussian:v=0.01", False),
    ("corner", (0.5, 0.45, 0.3), "cubic:R=0.3", False),
    ("corner", (0.3, 0.4, 0.5), "skin", False),
    ("slab", (0.05, 0.0, 0.0), "gaussian:v=0.01", True),
    ("slab", (0.05, 0.0, 0.0), "skin", False),
    ("slab-thin", (0.0, 0.2, 0.0), "gaussian:v=0.01", True),
]


def unbiased_strategies(normal_reaches_all: bool) -> list[Strategy]:
    return ALL_STRATEGIES if normal_reaches_all else [s for s in PROBE_STRATEGIES if s.axis != "normal"]


COMPARISONS = sum(3 * len(unbiased_strategies(c[3])) for c in CASES)
Z_BOUND = sidak_z(0.01, COMPARISONS)


def z_scores(scene_name, point, profile_spec, strategy, seed=7) -> np.ndarray:
    scene, profile = load_scene(scene_name), parse_profile(profile_spec)
    estimate = estimate_point(scene, profile, strategy, point, SAMPLES, seed)
    return (estimate.value - exact_value(scene, profile, point)) / estimate.stderr


@pytest.mark.parametrize("scene_name, point, profile_spec, normal_ok", CASES,
                         ids=[f"{c[0]}-{c[2]}-{i}" for i, c in enumerate(CASES)])
def test_unbiased_strategies_match_exact(scene_name, point, profile_spec, normal_ok):
    """|mean - exact| / stderr stays below the Šidák bound for every unbiased strategy."""
    worst = {s.name: float(np.max(np.abs(z_scores(scene_name, point, profile_spec, s))))
             for s in unbiased_strategies(normal_ok)}
    assert max(worst.values()) < Z_BOUND, worst


@pytest.mark.parametrize("strategy", [Strategy("normal", "mis", "all"), Strategy.uniform_disk()],
                         ids=lambda s: s.name)
def test_axis_normal_is_biased_at_a_cube_edge(strategy):
    """Probes along N alone never cross the face at 90°: the harness detects that bias.

    0.05 mm from the edge of a unit cube, the neighbouring face holds about a
    third of the kernel's energy; the bias is hundreds of standard errors.
    """
    z = z_scores("corner", (0.5, 0.45, 0.0), "gaussian:v=0.01", strategy)
    assert np.all(z < -Z_BOUND)


def test_uniform_one_agrees_with_all():
    """uniform-one agrees with `all` on the thin slab, where probes along N find two hits
    (two-sample z-test, 1% false-positive rate; forgetting the factor n is a ~40% bias here).
    reservoir-4 keeps every hit of a convex object (at most 2): test_hit_selection covers it."""
    scene, profile = load_scene("slab-thin"), parse_profile("gaussian:v=0.01")
    point = (0.02, 0.0, 0.0)
    subset = estimate_point(scene, profile, Strategy("mis-pbrt", "mis", "uniform-one"), point, SAMPLES, 3)
    every = estimate_point(scene, profile, Strategy("mis-pbrt", "mis", "all"), point, SAMPLES, 4)
    z = (subset.value - every.value) / np.hypot(subset.stderr, every.stderr)
    assert np.all(np.abs(z) < stats.norm.isf(0.005 / 3))


# (mutant, case in CASES, strategy): where each defect shows, and the |z| it reached (module docstring)
MUTANT_CASES = [
    ("drop_cosine", CASES[2], "mis-uniform/mis/all"),
    ("axis_weight_one_third", CASES[5], "mis-pbrt/mis/all"),
    ("no_rm_cut", CASES[9], "mis-uniform/mis/all"),
    ("lobe_pmf_off", CASES[0], "normal/mis/all"),
    ("hit_counted_twice", CASES[10], "normal/mis/all"),
]


@pytest.mark.parametrize("mutant, case, strategy", MUTANT_CASES, ids=[m[0] for m in MUTANT_CASES])
def test_each_mutant_is_caught(monkeypatch, mutant, case, strategy):
    """The bound of `test_unbiased_strategies_match_exact` rejects the mutant on its case."""
    mutations.MUTANTS[mutant](monkeypatch)
    scene_name, point, profile_spec, _ = case
    assert np.max(np.abs(z_scores(scene_name, point, profile_spec, Strategy.parse(strategy)))) > Z_BOUND
