"""Hit selection (SPEC §3): the subset estimators are unbiased for the sum over hits, in both
implementations, with more hits than `reservoir-4` keeps (synthetic hits: convex scenes give at most 2)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from impl_numpy import selection
from reference.probe import select_hits


@pytest.mark.parametrize("mode, keep", [("uniform-one", 1), ("reservoir-4", 4)])
def test_subset_estimator_is_unbiased_with_many_hits(mode, keep):
    """Seven hits per segment, a random subset kept: the mean over keys equals the sum.

    z-test at a 1% false-positive rate; a missing n / min(n, keep) factor is a bias of 7x or 1.75x.
    """
    rng = np.random.default_rng(11)
    trials, hits = 200_000, 7
    values = np.arange(1.0, hits + 1.0)
    per_hit = np.broadcast_to(values[None, :, None], (trials, hits, 3)).copy()
    valid = np.ones((trials, hits), dtype=bool)
    valid[:, 5:] = rng.random((trials, 2)) < 0.5       # a varying number of hits, 5 to 7
    out = select_hits(per_hit, valid, mode, rng.random((trials, hits)))[:, 0]
    exact = (per_hit[..., 0] * valid).sum(axis=1).mean()
    z = (out.mean() - exact) / (out.std(ddof=1) / np.sqrt(trials))
    assert abs(z) < stats.norm.isf(0.005)


def test_all_sums_every_valid_hit():
    per_hit = np.array([[[1.0] * 3, [2.0] * 3, [0.0] * 3]])
    valid = np.array([[True, True, False]])
    np.testing.assert_array_equal(select_hits(per_hit, valid, "all", np.zeros((1, 3))), [[3.0] * 3])


@pytest.mark.parametrize("mode, keep", [("uniform-one", 1), ("reservoir-4", 4)])
def test_embree_subset_estimator_is_unbiased_with_many_hits(mode, keep):
    """impl_numpy.selection on 5 to 7 hits per segment (its subsampling branch for reservoir-4):
    the weighted sum of the kept hits has the mean of the full sum (z test, 1% false-positive rate;
    a missing n / min(n, keep) is a bias of 1.75x or more, hundreds of standard errors here), and
    each segment keeps exactly min(n, keep) hits."""
    rng = np.random.default_rng(12)
    trials = 200_000
    count = np.where(rng.random(trials) < 0.5, 7, 5)
    ray = np.repeat(np.arange(trials), count)                       # hits grouped by segment
    value = np.concatenate([np.arange(1.0, n + 1.0) for n in count])
    kept, weight = selection.select_hits(ray, trials, mode, rng)
    assert np.array_equal(np.bincount(ray[kept], minlength=trials), np.minimum(count, keep))
    out = np.bincount(ray[kept], weights=weight * value[kept], minlength=trials)
    exact = np.bincount(ray, weights=value, minlength=trials)
    z = (out - exact).mean() / (out - exact).std(ddof=1) * np.sqrt(trials)
    assert abs(z) < stats.norm.isf(0.005)
