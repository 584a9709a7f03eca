"""Batch means: which of a pixel's samples fall in which of the image's `BATCHES` batches.

The bias test (metrics/job.py, docs/statistics.md) needs independent
replicas of the whole image. Each sample of pixel ``p`` (row-major index over
the full image, masked or not) goes to one of ``B = BATCHES`` batches:

- ``spp >= B``: sample ``s`` (0-based, in the order drawn) goes to batch
  ``floor(s B / spp)``: contiguous runs of ``spp / B`` samples;
- ``spp < B``: sample ``s`` goes to batch ``(p spp + s) mod B``: the pixels
  rotate through the batches, so every batch holds about ``n spp / B`` samples.

Batches hold disjoint samples, so their image means are independent. An
implementation stores per pixel the mean of its samples in each batch (0
where the batch holds none of them); `batch_counts` recovers the counts from
``p`` and ``spp`` alone, so the counts are not stored.
"""

from __future__ import annotations

import numpy as np

BATCHES = 16


def batch_of(pixel: np.ndarray, sample: np.ndarray, spp: int, batches: int = BATCHES) -> np.ndarray:
    """The batch of sample `sample` of pixel `pixel` (broadcast together), by the rule above."""
    pixel, sample = np.asarray(pixel, dtype=np.int64), np.asarray(sample, dtype=np.int64)
    pixel, sample = np.broadcast_arrays(pixel, sample)
    return (sample * batches) // spp if spp >= batches else (pixel * spp + sample) % batches


def batch_counts(pixel: np.ndarray, spp: int, batches: int = BATCHES) -> np.ndarray:
    """How many of each pixel's `spp` samples fall in each batch, shape ``pixel.shape + (batches,)``."""
    pixel = np.asarray(pixel, dtype=np.int64)
    b = np.arange(batches)
    if spp >= batches:
        counts = (-(b * spp) // batches) - (-((b + 1) * spp) // batches)  # ceil((b+1) spp/B) - ceil(b spp/B)
        return np.broadcast_to(counts, pixel.shape + (batches,)).copy()
    return ((b - pixel[..., None] * spp) % batches < spp).astype(np.int64)


def batch_means(values: np.ndarray, pixel: np.ndarray, spp: int, batches: int = BATCHES) -> np.ndarray:
    """Per-batch means of each pixel's samples, ``values`` (n, spp, 3) -> (n, batches, 3), 0 where empty."""
    n = values.shape[0]
    which = batch_of(np.asarray(pixel)[:, None], np.arange(spp)[None, :], spp, batches)  # (n, spp)
    sums = np.zeros((n, batches, values.shape[-1]))
    np.add.at(sums, (np.arange(n)[:, None], which), values)
    counts = batch_counts(pixel, spp, batches)
    return np.where(counts[..., None] > 0, sums / np.maximum(counts, 1)[..., None], 0.0)
