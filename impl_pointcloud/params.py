"""The point cloud's parameters, checked before anything is allocated (docs/point-clouds.md).

- ``spacing``: the mean distance between neighbouring points, in mm (> 0). Each point stands
  for about spacing² of surface.
- ``epsilon``: the octree's error criterion ε, the largest solid angle ΔΩ = A_v / |x - P_v|²
  under which a node stands for its points (Jensen and Buhler 2002, the hierarchical
  evaluation); 0 <= ε <= `EPSILON_MAX`; ε = 0 is the exact sum over every point within Rm.
- ``max_bytes``: the largest point set the pre-pass may allocate (default `MAX_BYTES`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bssrdf_api.errors import InputError

EPSILON_MAX = 1.0          # a node as wide as it is far (1 sr) is the coarsest approximation we allow
MAX_BYTES = 512 * 1024**2  # 512 MiB of points by default (peak memory is about 3x: the index, temporaries)
PARAMS = ("spacing", "epsilon", "max_bytes")


@dataclass(frozen=True)
class PointCloudParams:
    spacing: float
    epsilon: float = 0.0
    max_bytes: int = MAX_BYTES


def _number(params: dict, name: str, default=None) -> float:
    value = params.get(name, default)
    if value is None:
        raise InputError(name, "is required by implementation point-cloud (the points' mean spacing in mm)")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(name, f"must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(number):
        raise InputError(name, f"must be a finite number, got {value!r}")
    return number


def check_params(params: dict | None) -> PointCloudParams:
    """The parameters of one point-cloud job, or an `InputError` naming the bad one."""
    params = dict(params or {})
    unknown = sorted(set(params) - set(PARAMS))
    if unknown:
        raise InputError(unknown[0], f"is not a parameter of point-cloud (known: {', '.join(PARAMS)})")
    spacing = _number(params, "spacing")
    if spacing <= 0:
        raise InputError("spacing", f"must be > 0 mm, got {spacing:g}")
    epsilon = _number(params, "epsilon", 0.0)
    if not 0 <= epsilon <= EPSILON_MAX:
        raise InputError("epsilon", f"must lie in [0, {EPSILON_MAX:g}] (a solid angle in sr; 0: the exact sum), "
                                    f"got {epsilon:g}")
    max_bytes = _number(params, "max_bytes", MAX_BYTES)
    if max_bytes <= 0:
        raise InputError("max_bytes", f"must be > 0, got {max_bytes:g}")
    return PointCloudParams(spacing, epsilon, int(max_bytes))
