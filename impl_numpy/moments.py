"""Running per-point moments, merged batch by batch, and what the verdicts need per pixel.

`Moments`: count, mean, sums of squared and cubed deviations and of the
channel pairs' cross deviations (Chan, Golub & LeVeque 1979 for the second
moments, Pébay 2008 eq. 2.1 for the third: pairwise updates, no cancellation
however many samples are accumulated).
`PixelMoments` adds, per pixel, the sums of its samples in each batch of
`bssrdf_api.batches` and its largest samples (`bssrdf_api.tail`), all in one
pass over a tile's samples (`_accumulate`, numba).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bssrdf_api.batches import BATCHES, batch_counts
from bssrdf_api.tail import PER_PIXEL

PAIRS = ((0, 1), (0, 2), (1, 2))  # channel pairs of the cross moments: RG, RB, GB


class Moments:
    """Count, mean, M2, M3 and cross M2 (channel pairs `PAIRS`) of the per-sample values at each of
    `m` points (3 channels)."""

    def __init__(self, m: int):
        self.count = 0
        self.mean = np.zeros((m, 3))
        self.m2 = np.zeros((m, 3))
        self.cross = np.zeros((m, 3))
        self.m3 = np.zeros((m, 3))

    def add(self, values: np.ndarray) -> None:
        """Merge a batch of values, shape (m, s, 3)."""
        mean = values.mean(axis=1)
        dev = values - mean[:, None, :]
        dev2 = dev * dev
        self.merge(values.shape[1], mean, dev2.sum(axis=1), _pairs(dev, dev).sum(axis=1),
                   (dev2 * dev).sum(axis=1))

    def merge(self, count: int, mean: np.ndarray, m2: np.ndarray, cross: np.ndarray, m3: np.ndarray) -> None:
        """Merge the moments of `count` other samples at the same points."""
        total = self.count + count
        delta = mean - self.mean
        weight = self.count * count / total
        self.m3 = (self.m3 + m3 + delta**3 * weight * (self.count - count) / total
                   + 3.0 * delta * (self.count * m2 - count * self.m2) / total)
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

    def third_moment_of_mean(self) -> np.ndarray:
        """``M3 / count^3``: the samples' third central moment scaled as the mean's (0 with one sample)."""
        return self.m3 / float(self.count) ** 3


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
        self.largest = np.full((len(pixel), PER_PIXEL), -np.inf)  # each pixel's largest sample sizes: min-heaps

    def add(self, values: np.ndarray) -> None:
        """Merge the next ``s`` samples of every pixel, ``values`` (m, s, 3)."""
        values = np.ascontiguousarray(values, dtype=np.float64)
        _accumulate(values, self.count, self.pixel, self.spp, self.mean, self.m2, self.m3, self.cross,
                    self.batch_sums, self.largest)
        self.count += values.shape[1]

    def batch_means(self) -> np.ndarray:
        """Per-pixel batch means (m, BATCHES, 3), 0 in batches that hold none of the pixel's samples."""
        counts = batch_counts(self.pixel, self.spp)[..., None]
        return np.where(counts > 0, self.batch_sums / np.maximum(counts, 1), 0.0)


@njit(cache=True, nogil=True, inline="always")
def _replace_smallest(heap, i, size):
    """Put `size` in place of the smallest of row i of `heap`, each row a binary min-heap (the smallest
    at column 0): a sift-down of log2(PER_PIXEL) steps instead of a scan for the new smallest
    (`moments.add` with the scalar sums: 8.1-8.5 -> 6.6-6.9 ns per sample on uniform values,
    `tools.stage_costs`). Only the row's set of values is read (`bssrdf_api.tail`)."""
    m, j = heap.shape[1], 0
    while 2 * j + 1 < m:
        child = 2 * j + 1
        if child + 1 < m and heap[i, child + 1] < heap[i, child]:
            child += 1
        if not heap[i, child] < size:
            break
        heap[i, j] = heap[i, child]
        j = child
    heap[i, j] = size


@njit(cache=True, nogil=True)
def _accumulate(values, count, pixel, spp, mean, m2, m3, cross, batch_sums, largest):
    """`PixelMoments.add` in one pass, in place: per pixel, the batch's own mean, M2, M3 and cross M2
    merged as in `Moments.merge`, its samples added to their batches and their sizes (channel sums) to
    the pixel's `PER_PIXEL` largest (`_replace_smallest`). The batch rule is
    `bssrdf_api.batches.batch_of`'s, inline: calling it per batch cost 3-5% of the corner's CPU
    (0.35 against 0.33-0.34 us); tests/test_batches.py holds the two to the same batch means.
    Sums are scalars, not 3-arrays, which LLVM must assume alias the outputs."""
    m, s = values.shape[0], values.shape[1]
    total = count + s
    weight = count * s / total
    for i in range(m):
        o0 = o1 = o2 = 0.0
        for k in range(s):
            sample = count + k
            b = (sample * BATCHES) // spp if spp >= BATCHES else (pixel[i] * spp + sample) % BATCHES
            v0, v1, v2 = values[i, k, 0], values[i, k, 1], values[i, k, 2]
            batch_sums[i, b, 0] += v0
            batch_sums[i, b, 1] += v1
            batch_sums[i, b, 2] += v2
            o0, o1, o2 = o0 + v0, o1 + v1, o2 + v2
            size = v0 + v1 + v2
            if size > largest[i, 0]:
                _replace_smallest(largest, i, size)
        own = (o0 / s, o1 / s, o2 / s)
        p0 = p1 = p2 = a0 = a1 = a2 = c0 = c1 = c2 = 0.0
        for k in range(s):
            d0, d1, d2 = values[i, k, 0] - own[0], values[i, k, 1] - own[1], values[i, k, 2] - own[2]
            p0, p1, p2 = p0 + d0 * d1, p1 + d0 * d2, p2 + d1 * d2  # PAIRS: RG, RB, GB
            a0, a1, a2 = a0 + d0 * d0, a1 + d1 * d1, a2 + d2 * d2
            c0, c1, c2 = c0 + d0 * d0 * d0, c1 + d1 * d1 * d1, c2 + d2 * d2 * d2
        pair, acc2, acc3 = (p0, p1, p2), (a0, a1, a2), (c0, c1, c2)
        for c in range(3):
            delta = own[c] - mean[i, c]
            x, y = (0, 0, 1)[c], (1, 2, 2)[c]
            cross[i, c] += pair[c] + (own[x] - mean[i, x]) * (own[y] - mean[i, y]) * weight
            m3[i, c] += (acc3[c] + delta ** 3 * weight * (count - s) / total
                         + 3.0 * delta * (count * acc2[c] - s * m2[i, c]) / total)
            m2[i, c] += acc2[c] + delta * delta * weight
        for c in range(3):
            mean[i, c] += (own[c] - mean[i, c]) * (s / total)
