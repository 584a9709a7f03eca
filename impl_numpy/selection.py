"""Which hits of a probe segment contribute, and with what weight (SPEC §3, hits modes).

- ``all``: every hit, weight 1 (the talk);
- ``uniform-one``: one hit chosen uniformly, weight n (pbrt-v3/v4, appleseed);
- ``reservoir-4``: min(n, 4) hits chosen uniformly without replacement, weight
  n / min(n, 4) (Cycles).

A uniform subset of size m is the m hits with the smallest i.i.d. uniform keys
(one compiled pass over the sorted hits, numba).
"""

from __future__ import annotations

import numpy as np
from numba import njit

KEPT = {"uniform-one": 1, "reservoir-4": 4}


def select_hits(ray: np.ndarray, n_rays: int, mode: str, rng: np.random.Generator):
    """Indices of the kept hits and their weights, for hits belonging to segments `ray` (h,), sorted
    (as `probe_hits` returns them): per segment, ordered by key."""
    if mode == "all":
        return np.arange(ray.size), np.ones(ray.size)
    keys = rng.random(ray.size)
    return _smallest_keys(np.ascontiguousarray(ray, dtype=np.int64), keys, KEPT[mode])


@njit(cache=True, nogil=True)
def _smallest_keys(ray, keys, m):
    """The min(n, m) hits of smallest key of each segment (n hits), in key order (ties: the first hit),
    and the weight n / min(n, m) of each: one pass with an insertion buffer of m entries."""
    h = len(ray)
    kept, weight = np.empty(h, np.int64), np.empty(h)
    buffer = np.empty(m, np.int64)
    out = start = 0
    while start < h:
        end = start + 1
        while end < h and ray[end] == ray[start]:
            end += 1
        if end < h and ray[end] < ray[start]:
            raise ValueError("select_hits: hits must be sorted by segment")
        size = 0
        for i in range(start, end):
            if size == m and not keys[i] < keys[buffer[m - 1]]:
                continue
            j = min(size, m - 1)
            while j > 0 and keys[i] < keys[buffer[j - 1]]:
                buffer[j] = buffer[j - 1]
                j -= 1
            buffer[j] = i
            size = min(size + 1, m)
        for j in range(size):
            kept[out], weight[out] = buffer[j], (end - start) / size
            out += 1
        start = end
    return kept[:out], weight[:out]


def select_one_by_rank(ray: np.ndarray, n_rays: int, u: np.ndarray, first: int | None = None):
    """One hit per segment, the ``floor(u n)``-th in order along it, and its weight n.

    pbrt-v3 ``Sample_Sp``: ``selected = Clamp((int)(u1 * nFound), 0, nFound - 1)``;
    appleseed ``do_sample``: ``i = truncate(s * sample_count)`` over the `first`
    candidates only (``MaxCandidateCount``). `ray` (h,) is sorted and in order
    along each segment (as `probe_hits` returns it); `u` holds one uniform per segment.
    """
    total = np.bincount(ray, minlength=n_rays)
    count = total if first is None else np.minimum(total, first)
    offset = np.cumsum(total) - total
    live = np.nonzero(count > 0)[0]
    rank = np.minimum((u[live] * count[live]).astype(np.int64), count[live] - 1)
    return offset[live] + rank, count[live].astype(np.float64)
