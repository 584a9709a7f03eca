"""Running per-point mean and sum of squared deviations, merged batch by batch.

Chan, Golub & LeVeque (1979), pairwise update: no cancellation in the variance
however many samples are accumulated.
"""

from __future__ import annotations

import numpy as np


class Moments:
    """Count, mean and M2 of the per-sample values at each of `m` points (3 channels)."""

    def __init__(self, m: int):
        self.count = 0
        self.mean = np.zeros((m, 3))
        self.m2 = np.zeros((m, 3))

    def add(self, values: np.ndarray) -> None:
        """Merge a batch of values, shape (m, s, 3)."""
        mean = values.mean(axis=1)
        self.merge(values.shape[1], mean, ((values - mean[:, None, :]) ** 2).sum(axis=1))

    def merge(self, count: int, mean: np.ndarray, m2: np.ndarray) -> None:
        """Merge the moments of `count` other samples at the same points."""
        total = self.count + count
        delta = mean - self.mean
        self.mean = self.mean + delta * (count / total)
        self.m2 = self.m2 + m2 + delta * delta * (self.count * count / total)
        self.count = total

    def variance_of_mean(self) -> np.ndarray:
        """Sample variance / count (inf with a single sample, as the reference)."""
        if self.count < 2:
            return np.full_like(self.mean, np.inf)
        return self.m2 / (self.count - 1) / self.count
