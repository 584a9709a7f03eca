"""Broken pixels (metrics.job.broken_pixels): NaN, or infinite where the reference is finite; a float64
value beyond float32's range is infinite, as the stored EXR holds it (the fast path's `cycles-5.0-area`
once gave 1e190 on the plane: a hit whose float32 position fell on P, docs/cycles.md)."""

from __future__ import annotations

import numpy as np

from metrics.job import broken_pixels


def test_a_value_beyond_float32_range_is_an_inf_pixel():
    ref, mask = np.full((4, 4, 3), 0.4), np.ones((4, 4), bool)
    mean = ref.copy()
    mean[1, 2, 0] = 1.6e190
    mean[3, 3, 1] = 3.0e38              # within float32's range: a finite, if absurd, value
    assert broken_pixels(mean, ref, mask) == (0, 1)
    mean[0, 0, 2] = np.nan
    assert broken_pixels(mean, ref, mask) == (1, 1)
    assert broken_pixels(mean, ref, np.zeros((4, 4), bool)) == (0, 0)
