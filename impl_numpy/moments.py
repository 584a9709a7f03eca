"""Running per-point moments, merged batch by batch, and what the verdicts need per pixel.

`Moments`: count, mean, sum of squared deviations and of the channel pairs'
cross deviations (Chan, Golub & LeVeque 1979, pairwise update: no
cancellation however many samples are accumulated).
`PixelMoments` adds, per pixel, the sums of its samples in each batch of
`bssrdf_api.batches` and its largest samples (`bssrdf_api.tail`).
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.batches import BATCHES, batch_counts, batch_of
from bssrdf_api.tail import keep_largest

PAIRS = ((0, 1), (0, 2), (1, 2))  # channel pairs of the cross moments: RG, RB, GB


class Moments:
    """Count, mean, M2 and cross M2 (channel pairs `PAIRS`) of the per-sample values at each of
    `m` points (3 channels)."""

    def __init__(self, m: int):
        self.count = 0
        self.mean = np.zeros((m, 3))
        self.m2 = np.zeros((m, 3))
        self.cross = np.zeros((m, 3))

    def add(self, values: np.ndarray) -> None:
        """Merge a batch of values, shape (m, s, 3)."""
        mean = values.mean(axis=1)
        dev = values - mean[:, None, :]
        self.merge(values.shape[1], mean, (dev**2).sum(axis=1), _pairs(dev, dev).sum(axis=1))

    def merge(self, count: int, mean: np.ndarray, m2: np.ndarray, cross: np.ndarray) -> None:
        """Merge the moments of `count` other samples at the same points."""
        total = self.count + count
        delta = mean - self.mean
        weight = self.count * count / total
        self.mean = self.mean + delta * (count / total)
        self.m2 = self.m2 + m2 + delta * delta * weight
        self.cross = self.cross + cross + _pairs(delta, delta) * weight
        self.count = total

    def variance_of_mean(self) -> np.ndarray:
        """Sample variance / count (inf with a single sample, as the reference)."""
        if self.count < 2:
            return np.full_like(self.mean, np.inf)
        return self.m2 / (self.count - 1) / self.count

    def covariance_of_mean(self) -> np.ndarray:
        """Sample covariance / count of the channel pairs `PAIRS` (inf with a single sample)."""
        if self.count < 2:
            return np.full_like(self.mean, np.inf)
        return self.cross / (self.count - 1) / self.count


def _pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products of the channel pairs `PAIRS` along the last axis."""
    return np.stack([a[..., i] * b[..., j] for i, j in PAIRS], axis=-1)


class PixelMoments(Moments):
    """`Moments` of the pixels `pixel` (row-major indices, (m,)), plus batch sums and largest samples.

    Samples must arrive in order: ``add`` takes the next ``s`` samples of every pixel.
    """

    def __init__(self, pixel: np.ndarray, spp: int):
        super().__init__(len(pixel))
        self.pixel, self.spp = np.asarray(pixel, dtype=np.int64), int(spp)
        self.batch_sums = np.zeros((len(pixel), BATCHES, 3))
        self.largest = None

    def add(self, values: np.ndarray) -> None:
        m, s, _ = values.shape
        which = batch_of(self.pixel[:, None], self.count + np.arange(s)[None, :], self.spp)   # (m, s)
        cell = (np.arange(m)[:, None] * BATCHES + which).ravel()
        for c in range(3):
            self.batch_sums[..., c] += np.bincount(cell, weights=values[..., c].ravel(),
                                                   minlength=m * BATCHES).reshape(m, BATCHES)
        self.largest = keep_largest(self.largest, values.sum(axis=2))
        super().add(values)

    def batch_means(self) -> np.ndarray:
        """Per-pixel batch means (m, BATCHES, 3), 0 in batches that hold none of the pixel's samples."""
        counts = batch_counts(self.pixel, self.spp)[..., None]
        return np.where(counts > 0, self.batch_sums / np.maximum(counts, 1), 0.0)
