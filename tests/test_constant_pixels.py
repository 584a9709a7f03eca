"""Pixels whose samples do not vary: a black image is a bias, an exact constant pixel is not (issue 30).

The bound of metrics/constant.py judges an image the variance test holds back (no effective samples):
``p <= exp(-S)`` for any estimator with at least 100 effective samples (its false-positive rate is at
most its level on such a null: `test_near_blind_unbiased_images_raise_no_alarm`, 400 seeds, none below
1e-6). Power, shown by a mutation: a plug-in strategy written from docs/plugins.md whose probe segments
cover only the middle half of each chord never reaches the lit back face of `slab` and renders
black; it is flagged in every one of 8 seeds with p ~ 1e-43, in the job's verdict, the run's verdict
and the significance map. The lit plane under axis `normal` has constant pixels equal to the exact
value (and some at a shadow's edge that missed a 5e-4 share of their kernel): flagged in none of 8.
Against a ground truth the reference's variance carries the test of a constant image (400 seeds: p
uniform, KS at 1e-3; a 2% dark constant image flagged in all).
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from bssrdf_api import registry
from bssrdf_api.results import RenderResult
from bssrdf_api.scene import load_scene
from metrics.job import bias_metrics, job_metrics
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import Strategy
from reports.images import bias_map
from suites.store import run_verdicts
from tests.plugins import ROOT, register

SEEDS = range(8)


def half_chord_hook() -> str:
    """The strategy of docs/plugins.md with its probe segments over the middle half of each chord only."""
    text = (ROOT / "docs" / "plugins.md").read_text().split("```python\n# my_sampler.py\n", 1)[1].split("```", 1)[0]
    full = "return Probes(disk - h[:, None] * a, a, 2 * h, frames)"
    assert full in text
    return text.replace(full, "return Probes(disk - 0.5 * h[:, None] * a, a, h, frames)")


@pytest.fixture
def half_chord(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "half_chord.py").write_text(half_chord_hook())
    register(site, "half-chord", {"bssrdf_bench.strategies": {"half-chord": "half_chord:SAMPLER"}})
    monkeypatch.syspath_prepend(str(site))
    registry._entry_points.cache_clear()
    yield registry.implementation("half-chord")
    registry._entry_points.cache_clear()
    sys.modules.pop("half_chord", None)


def _jobs(impl, scene_name, strategy, spp):
    scene, profile = load_scene(scene_name).with_resolution((16, 16)), parse_profile("gaussian:v=0.01")
    ref, mask = exact_image(scene, profile)
    for seed in SEEDS:
        result = impl.render(scene, profile, strategy, spp, seed, threads=1)
        yield result, ref, mask & result.mask


def test_a_black_image_is_flagged_in_every_seed(half_chord):
    rows, marked = [], []
    for result, ref, mask in _jobs(half_chord, "slab", Strategy(), 64):
        assert np.all(result.mean == 0) and np.all(result.var == 0)  # the defect: black, zero variance
        m = job_metrics(result, ref, mask)
        assert m["bias_constant"] == 3 * np.sum(mask & (ref > 0).all(axis=-1)) and m["bias_p_sidak"] < 1e-40, m
        rows.append(m)
        bm = bias_map(result.mean, result.var, ref, mask, spp=result.spp)
        marked.append(bm.constant == m["bias_constant"] and np.all(bm.sign[mask & (ref > 0).all(-1)] == -1))
    run = run_verdicts(pd.DataFrame(rows))
    assert run["bias_detected"].tolist() == [1.0] * len(SEEDS) and all(marked)


def test_the_lit_plane_under_axis_normal_is_flagged_in_none():
    rows, constant = [], 0
    for result, ref, mask in _jobs(registry.implementation("embree"), "plane", Strategy("normal", "mis", "all"), 256):
        m = job_metrics(result, ref, mask)
        zero_var = mask[..., None] & (result.var == 0)
        constant += int(zero_var.sum())
        rows.append(m)
    run = run_verdicts(pd.DataFrame(rows))
    assert constant > 1000  # zero variance equal to the exact value: most of the lit plane
    assert run["bias_detected"].tolist() == [0.0] * len(SEEDS), run["bias_p_sidak"].tolist()


def _constant_result(value: np.ndarray, spp: int = 256) -> RenderResult:
    shape = value.shape[:2]
    return RenderResult(mean=value, var=np.zeros_like(value), mask=np.ones(shape, bool), spp=spp, seconds=1.0,
                        probe_rays=0, cov=np.zeros_like(value))


def test_near_blind_unbiased_images_raise_no_alarm():
    """False-positive rate at the bound's floor: unbiased images of 16 x 16 px x 64 spp whose samples
    are 1/q with probability q, q chosen for 100 effective samples (Bernoulli hits, 0.6% of samples):
    the variance test holds back the images with fewer than 10 effective samples seen, and their
    bound stays above 1e-6 in 400 seeds (none below: P(black) = exp(-100) at this q)."""
    rng, spp, n = np.random.default_rng(30), 64, 256
    q = 100 / (spp * n)
    low = []
    for _ in range(400):
        hits = rng.binomial(spp, q, size=(16, 16, 1)) * np.ones(3)
        mean, var = hits / (q * spp), hits * (1 - q) / q**2 / spp**2  # binomial estimate of its variance
        result = RenderResult(mean=mean, var=var, mask=np.ones((16, 16), bool), spp=spp, seconds=1.0, probe_rays=0)
        p = bias_metrics(result, np.ones((16, 16, 3)), result.mask).get("bias_p_sidak", np.nan)
        low.append(p < 1e-6)
    assert not any(low)


def test_a_ground_truth_carries_the_test_of_a_constant_image():
    """Against a noisy reference (variance 1e-4 per pixel) a constant image equal to the truth gives
    uniform p-values over 400 seeds (share below 0.05 in the binomial 99.9% interval, KS at 1e-3);
    the same image 2% dark (z ~ 32) and a black one are flagged in every seed. Before, both read
    not testable (no effective samples)."""
    rng = np.random.default_rng(31)
    truth, ref_var = np.ones((16, 16, 3)), np.full((16, 16, 3), 1e-4)
    p_null, flagged = [], 0
    for _ in range(400):
        ref = truth + rng.normal(0, 1e-2, (16, 16, 1)) * np.ones(3)
        result = _constant_result(truth)
        p_null.append(bias_metrics(result, ref, result.mask, ref_var)["bias_p_sidak"])
        for dark in (0.98, 0.0):
            dim = _constant_result(truth * dark)
            flagged += bias_metrics(dim, ref, dim.mask, ref_var)["bias_detected"] == 1
    p_null = np.array(p_null)
    lo, hi = stats.binom.interval(0.999, len(p_null), 0.05)
    assert lo <= np.sum(p_null < 0.05) <= hi and stats.kstest(p_null, "uniform").pvalue > 1e-3
    assert flagged == 800
