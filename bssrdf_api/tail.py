"""The largest single samples of an image: the evidence of a heavy tail.

A sample's size is the sum of its three channels. Each pixel keeps its
`PER_PIXEL` largest samples while it is rendered (`keep_largest`); at the
end `tail_fields` keeps the image's `TAIL_SIZE` largest, in descending order,
and the largest ratio of a sample to its pixel's mean. The variance verdict
(metrics/variance_verdict.py: Hill's tail index) reads the tail; both are
stored in the image's metadata (bssrdf_api.exr).

The tail is of the samples themselves, not of their ratios to the pixel mean:
pooled over pixels, the ratios of a bounded estimator at pixels that reach the
light with probabilities p -> 0 (a terminator) form a tail of index 2 of their
own (P(ratio > r) ~ r^-2 for p spread evenly near 0), which would read as an
infinite variance.
"""

from __future__ import annotations

import numpy as np

PER_PIXEL = 16
TAIL_SIZE = 256


def keep_largest(current: np.ndarray | None, values: np.ndarray, m: int = PER_PIXEL) -> np.ndarray:
    """The `m` largest of ``current`` (n, m) and new sample sizes ``values`` (n, s), per row (-inf pads)."""
    pool = values if current is None else np.concatenate([current, values], axis=1)
    if pool.shape[1] < m:
        pool = np.concatenate([pool, np.full((len(pool), m - pool.shape[1]), -np.inf)], axis=1)
    return np.partition(pool, pool.shape[1] - m, axis=1)[:, -m:]


def tail_fields(largest: np.ndarray, pixel_mean: np.ndarray, size: int = TAIL_SIZE) -> dict:
    """The `RenderResult` fields ``tail`` (the image's `size` largest samples, descending) and
    ``max_sample_ratio`` (the largest ``sample / pixel mean``).

    Parameters
    ----------
    largest : (n, m) array
        Each pixel's largest sample sizes (channel sums), -inf where it has fewer.
    pixel_mean : (n,) array
        Each pixel's mean sample size; pixels with a mean of 0 have no ratio.
    """
    values = largest[np.isfinite(largest) & (largest > 0)]
    mean = np.asarray(pixel_mean, dtype=np.float64)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where((mean > 0) & np.isfinite(largest) & (largest > 0), largest / mean, 0.0)
    return {"tail": np.sort(values)[::-1][:size], "max_sample_ratio": float(ratio.max(initial=0.0))}
