"""Which hits of a probe segment contribute, and with what weight (SPEC §3, hits modes).

- ``all``: every hit, weight 1 (the talk);
- ``uniform-one``: one hit chosen uniformly, weight n (pbrt-v3/v4, appleseed);
- ``reservoir-4``: min(n, 4) hits chosen uniformly without replacement, weight
  n / min(n, 4) (Cycles).

A uniform subset of size m is the m hits with the smallest i.i.d. uniform keys.
"""

from __future__ import annotations

import numpy as np

KEPT = {"uniform-one": 1, "reservoir-4": 4}


def select_hits(ray: np.ndarray, n_rays: int, mode: str, rng: np.random.Generator):
    """Indices of the kept hits and their weights, for hits belonging to segments `ray` (h,)."""
    if mode == "all":
        return np.arange(ray.size), np.ones(ray.size)
    m = KEPT[mode]
    count = np.bincount(ray, minlength=n_rays)
    keys = rng.random(ray.size)
    order = np.lexsort((keys, ray))
    first = np.cumsum(count) - count
    rank = np.arange(ray.size) - first[ray[order]]
    kept = order[rank < m]
    n = count[ray[kept]]
    return kept, n / np.minimum(n, m)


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
