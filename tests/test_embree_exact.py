"""The embree implementation against the exact L_c(P) at chosen points (SPEC §4), and a wrong pdf caught.

Each case is one shading point and one strategy; the statistic per channel is
z = (estimate - exact) / stderr over 2^17 samples (stderr floored at 1e-6 of the value) (the CLT holds well at that
count for these bounded-weight estimators). The family of 3 x cases z-tests is
Šidák-corrected to a false-positive rate of 1e-3.

Power: with the pdf scaled by 1.02 every estimate drops by 2 %. The cases'
relative standard errors are 0.02 % - 0.6 %, so the most precise cases move by
3 to 100 standard errors, against a Šidák threshold of |z| ~ 4.5: the wrong
pdf is caught with probability ~1 (the test asserts that it is).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from impl_numpy.render import estimate_point
from reference.exact import exact_value
from reference.profile import parse_profile
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene
from metrics.sidak import sidak_level

ALPHA = 1e-3
SPP = 1 << 17
SEED = 11
# Floor of the standard error, relative: float32 hit points resolve the value
# to ~1e-7, and a flat evenly lit face under axis `normal` has zero variance.
RESOLUTION = 1e-6
ALL_AXES = ("mis-uniform/mis/all", "mis-pbrt/single/reservoir-4", "normal/mis/uniform-one", "uniform-disk")
MIS_AXES = ALL_AXES[:2]  # within Rm of an edge axis `normal` is biased (SPEC §3)
# (scene, profile, point, strategies)
CASES = [
    ("plane", "gaussian:v=0.01", (0.05, 0.1, 0.0), ALL_AXES),
    ("plane", "skin", (-0.1, 0.3, 0.0), ALL_AXES),
    ("sphere", "gaussian:v=0.01", (0.0, 0.0, 1.0), ALL_AXES),
    ("sphere", "skin", (0.6, 0.0, 0.8), ALL_AXES),
    ("sphere", "gaussian:v=0.01", (-0.8, 0.0, 0.6), ALL_AXES),  # at the terminator
    ("corner", "gaussian:v=0.01", (0.05, -0.05, 0.5), ALL_AXES),  # > Rm from every edge
    ("corner", "gaussian:v=0.01", (0.4, 0.1, 0.5), MIS_AXES),  # 0.1 mm from an edge
    ("slab", "gaussian:v=0.01", (0.1, 0.2, 0.0), ALL_AXES),  # lit from behind, 0.25 mm thick
    ("slab-thin", "gaussian:v=0.01", (-0.05, 0.0, 0.0), MIS_AXES),  # in the shadow, 0.05 mm thick
]


def z_scores() -> np.ndarray:
    """z per case and channel, NaN where the exact value is 0 in a channel."""
    z = []
    for scene_name, profile_name, point, strategies in CASES:
        scene, profile = load_scene(scene_name), parse_profile(profile_name)
        exact = exact_value(scene, profile, np.array(point))
        for name in strategies:
            est = estimate_point(scene, profile, Strategy.parse(name), np.array(point), SPP, SEED)
            scale = np.hypot(est.stderr, RESOLUTION * exact)
            z.append(np.where(exact > 0, (est.value - exact) / np.where(scale > 0, scale, 1.0), np.nan))
    return np.array(z)


def rejects(z: np.ndarray) -> bool:
    """Two-sided z-tests, Šidák-corrected over every finite z, at family-wise level ALPHA."""
    z = z[np.isfinite(z)]
    level = sidak_level(ALPHA, z.size)
    return bool(np.min(2.0 * stats.norm.sf(np.abs(z))) < level)


def test_embree_matches_the_exact_values():
    """False-positive rate 1e-3; catches any bias above ~0.5 % at one point (missed hits, wrong E, wrong p)."""
    z = z_scores()
    assert not rejects(z), f"max |z| = {np.nanmax(np.abs(z)):.2f}"


def test_a_pdf_wrong_by_2_percent_is_caught(wrong_pdf):
    """The same test with the pdf scaled by 1.02 must reject (power ~1, see the module docstring)."""
    assert rejects(z_scores())
