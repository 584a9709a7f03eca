"""The data of the claims table's two point-cloud rows, from a run's jobs (docs/point-clouds.md).

The talk's closing comparison with the method Arnold used before it: disk sampling "has no
memory overhead", and "tight diffusion kernels can be used without penalty, while point cloud
based methods must ensure a minimum spacing close to the mean-free path or suffer loss of
detail". For each (scene, one Gaussian's v, resolution) this gathers

- the point cloud's sweep over its spacing s (implementation point-cloud, ε = 0, the exact
  sum): its relative RMS error against the exact image, its point set's bytes, its time; the
  jobs refused beyond the memory limit with the count and bytes they would need;
- the disk method's jobs (embree or reference, a SPEC §3 strategy): error, time, spp;

and interpolates (log-log, between the two measured spacings that bracket it) the spacing
at which the point cloud reaches 1% and the disk job's own error. The verdicts are built in
`reports.claims` (``claim_point_cloud_memory``, ``claim_point_cloud_spacing``).
"""

from __future__ import annotations

import math
import re

import numpy as np

from bssrdf_api.errors import InputError
from reference.lobes import GAUSSIAN_RM_FACTOR, GaussianLobe
from reference.profile import parse_profile
from reference.strategy import POINT_CLOUD, Strategy

TARGET_ERROR = 0.01  # "1% error": relative RMS error over the image
REFUSED = re.compile(r"needs ([\d,]+) points = ([\d,]+) bytes")
DISK_IMPLS = ("embree", "reference")
STRATIFIED_SLOPE = 2.0  # the exact sum's error ∝ s² (docs/point-clouds.md; tests/test_pointcloud.py)


def gaussian_v(spec) -> float | None:
    """v of a one-Gaussian profile at the default truncation, else None."""
    try:
        lobes = parse_profile(str(spec)).lobes
    except (InputError, OSError):
        return None
    one = len(lobes) == 1 and isinstance(lobes[0], GaussianLobe) and lobes[0].rm_k == GAUSSIAN_RM_FACTOR
    return lobes[0].v if one else None


def relative_error(img) -> float:
    """sqrt(sum (img - ref)² / sum ref²) over the pixel-channels both see."""
    seen = np.broadcast_to(img.mask[..., None], img.mean.shape)
    ref = np.asarray(img.ref, dtype=np.float64)[seen]
    total = float((ref**2).sum())
    return float(np.sqrt(((np.asarray(img.mean, dtype=np.float64)[seen] - ref) ** 2).sum() / total)) if total else math.nan


def _seconds(row) -> float:
    cpu = row.get("cpu_seconds", math.nan)
    return float(cpu) if cpu is not None and np.isfinite(cpu) and cpu > 0 else float(row["seconds"])


def _param(row, name):
    p = row.get("params")
    return p.get(name) if isinstance(p, dict) else None


def _res(row) -> str:
    return str(_param(row, "resolution"))


def _is_disk(strategy) -> bool:
    try:
        s = Strategy.parse(str(strategy))
    except InputError:
        return False
    return not (s.biased_by_construction or s.baseline)


def at_error(points: list[dict], error: float, key: str = "spacing") -> dict | None:
    """The largest spacing whose error is ``error``, interpolated log-log between the measured spacings
    that bracket it (errors fall with the spacing), with ``key``'s values at it; None when not bracketed."""
    pts = sorted((p for p in points if np.isfinite(p["error"]) and p["error"] > 0), key=lambda p: p["spacing"])
    for a, b in zip(pts, pts[1:]):
        if a["error"] <= error <= b["error"]:
            t = 0.0 if b["error"] == a["error"] else math.log(error / a["error"]) / math.log(b["error"] / a["error"])
            out = {"spacing": a["spacing"] * (b["spacing"] / a["spacing"]) ** t}
            for name in ("point_bytes", "point_count", "seconds"):
                out[name] = a[name] * (b[name] / a[name]) ** t
            return out
    return None


def _noisy_reference(row) -> bool:
    """Compared with a converged render or a ground truth (``cache/converged/...``), not the exact image:
    a mesh's point cloud, which the claims' rows leave out (their error is against the exact value)."""
    parts = str(row.get("exact_path") or "").split("/")
    return len(parts) > 2 and parts[1] in ("converged", "ground-truth")


def sweeps(results, images) -> dict[tuple, dict]:
    """Per (scene, v, resolution): ``points`` (the point cloud's ok jobs, ε = 0), ``refused`` (its jobs
    refused for memory: spacing, count, bytes) and ``disk`` (the disk method's ok jobs), all against the
    exact image."""
    out: dict[tuple, dict] = {}
    for _, row in results.iterrows():
        v = gaussian_v(row["profile"])
        if v is None or _noisy_reference(row):
            continue
        key = (row["scene"], v, _res(row))
        entry = out.setdefault(key, {"points": [], "refused": [], "disk": []})
        ok = row["status"] == "ok"
        if row["impl"] == POINT_CLOUD and row["strategy"] == POINT_CLOUD and not (_param(row, "epsilon") or 0):
            spacing = float(_param(row, "spacing"))
            found = None if ok else REFUSED.search(str(row.get("error") or ""))
            if ok and isinstance(row.get("exact_path"), str) and row["exact_path"]:
                entry["points"].append({"spacing": spacing, "error": relative_error(images(row)),
                                        "point_bytes": float(row["point_bytes"]), "point_count": float(row["point_count"]),
                                        "seconds": _seconds(row), "job_key": row["job_key"]})
            elif found:
                entry["refused"].append({"spacing": spacing, "point_count": int(found[1].replace(",", "")),
                                         "point_bytes": int(found[2].replace(",", "")), "job_key": row["job_key"]})
        elif ok and row["impl"] in DISK_IMPLS and _is_disk(row["strategy"]) and isinstance(row.get("exact_path"), str):
            entry["disk"].append({"impl": row["impl"], "strategy": row["strategy"], "spp": int(row["spp"]),
                                  "error": relative_error(images(row)), "seconds": _seconds(row),
                                  "triangles": float(row.get("triangles", math.nan)), "job_key": row["job_key"]})
    return {k: e for k, e in out.items() if e["points"] or e["refused"]}


def needed(entry: dict, error: float, v: float, ratio_hint: float | None = None) -> dict:
    """What the point cloud needs for ``error`` at kernel ``v``.

    `at_error` where two measured spacings bracket it; the coarsest spacing measured when it already
    reaches it (``coarsest``: at most these bytes); otherwise an estimate (``reached`` False): from the
    finest spacing that ran and its error slope (the stratified rate's 2 with one spacing), or, when every
    spacing was refused for memory, at ``ratio_hint`` × √v with the count of a refused job scaled as 1/s².
    """
    hit = at_error(entry["points"], error)
    if hit is not None:
        return {**hit, "reached": True, "coarsest": False}
    pts = sorted(entry["points"], key=lambda p: p["spacing"])
    if pts and pts[-1]["error"] <= error:  # the coarsest spacing measured already reaches it: an upper bound
        return {**{k: pts[-1][k] for k in ("spacing", "point_bytes", "point_count", "seconds")}, "reached": True,
                "coarsest": True}
    base, spacing = None, math.nan
    if pts and pts[0]["error"] > error:
        a = pts[0]
        slope = STRATIFIED_SLOPE
        if len(pts) >= 2 and pts[1]["error"] > a["error"]:
            slope = max(math.log(pts[1]["error"] / a["error"]) / math.log(pts[1]["spacing"] / a["spacing"]), 0.5)
        base, spacing = a, a["spacing"] * (error / a["error"]) ** (1 / slope)
    elif entry["refused"] and ratio_hint is not None and np.isfinite(ratio_hint):
        base, spacing = max(entry["refused"], key=lambda r: r["spacing"]), ratio_hint * math.sqrt(v)
    if base is None:
        return {"spacing": math.nan, "point_count": math.nan, "point_bytes": math.nan, "seconds": math.nan,
                "reached": False, "coarsest": False}
    scale = (base["spacing"] / spacing) ** 2
    return {"spacing": spacing, "point_count": base["point_count"] * scale, "point_bytes": base["point_bytes"] * scale,
            "seconds": math.nan, "reached": False, "coarsest": False}


def time_to_error(disk: dict, error: float) -> float:
    """A disk job's time to reach ``error`` (its error falls as 1/sqrt(time): Monte Carlo)."""
    return disk["seconds"] * (disk["error"] / error) ** 2


def disk_job(entry: dict, error: float = TARGET_ERROR) -> dict | None:
    """The disk method's job of an entry: of the fast path's (else the reference's) jobs with the most spp, the
    repeat (seed) with the shortest time to ``error``: timing noise only adds time, and so does a worker's
    one-off start (0.4 s CPU on its first job), which can fall on two of three repeats."""
    if not entry["disk"]:
        return None
    best = max((d["impl"] == "embree", d["spp"]) for d in entry["disk"])
    jobs = sorted((d for d in entry["disk"] if (d["impl"] == "embree", d["spp"]) == best),
                  key=lambda d: time_to_error(d, error))
    return jobs[0]
