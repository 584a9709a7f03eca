"""The memory and pre-pass time a job reports, for the claims that compare them (docs/point-clouds.md).

An implementation that keeps data per scene reports it in `RenderResult.extra`: the point
cloud (impl_pointcloud/render.py) its ``point_count``, ``point_bytes`` (the point set),
``index_bytes`` (its KD-tree or octree) and ``prepass_seconds``. The disk-sampling
implementations keep nothing per scene beyond the scene; the fast path reports its scene's
``triangles`` (impl_numpy/context.py: the sphere is tessellated finer for tighter kernels).
"""

from __future__ import annotations

import math

FOOTPRINT_NAMES = ("point_count", "point_bytes", "index_bytes", "prepass_seconds", "triangles")


def footprint(result) -> dict[str, float]:
    """The `FOOTPRINT_NAMES` of a `RenderResult`; NaN where it reports none."""
    extra = getattr(result, "extra", None) or {}
    return {name: float(extra.get(name, math.nan)) for name in FOOTPRINT_NAMES}
