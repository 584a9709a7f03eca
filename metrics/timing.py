"""CPU time of a job and the share of it spent tracing rays, from what an implementation reports.

Wall-clock seconds measure a job under whatever else the machine runs (other
workers, other users); the CPU time of the job's own threads does not. The
fast path reports both in `RenderResult.extra` (impl_numpy/render.py):
``job_cpu_seconds`` (thread CPU time of its tiles) and ``ray_cpu_seconds``
(the part inside Embree). Implementations that report neither get NaN.
"""

from __future__ import annotations

import math

TIMING_NAMES = ("cpu_seconds", "ray_time_share")


def timing(result) -> dict[str, float]:
    """``cpu_seconds`` and ``ray_time_share`` (ray CPU time / job CPU time) of a `RenderResult`; NaN where unknown."""
    extra = getattr(result, "extra", None) or {}
    cpu = float(extra.get("job_cpu_seconds", math.nan))
    rays = float(extra.get("ray_cpu_seconds", math.nan))
    return {"cpu_seconds": cpu, "ray_time_share": rays / cpu if cpu > 0 else math.nan}
