"""What a worker process does: render a job or a reference image, write its EXR, compute metrics.

These functions run on any executor (a local process, a Dask worker); they
never touch the store. They catch every error and hand it back as an
outcome, so that one failing job is recorded and the others go on.
"""

from __future__ import annotations

import hashlib
import math
import sys
import time
import traceback
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from bssrdf_api.registry import GROUND_TRUTH, implementation
from bssrdf_api.exr import read_exr, readable_exr, split_channels, write_exr
from reference.profile import parse_profile
from reference.strategy import Strategy
from reports.metrics import job_metrics
from suites.jobs import Job, Reference, with_resolution
from bssrdf_api.scene import load_scene


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def describe_error(exc: BaseException) -> str:
    """One line: the exception and where it was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _medium(spec_or_path: str):
    from impl_mitsuba.medium import parse_medium
    return parse_medium(spec_or_path)


def reference_content(ref: Reference) -> str:
    """What a reference image depends on: the scene's digest and the profile's spec or the medium."""
    scene = with_resolution(load_scene(ref.scene_src or ref.scene), ref.resolution)
    if ref.kind == "exact":
        return f"{scene.digest}|{parse_profile(ref.profile_src or ref.profile).spec}"
    medium = _medium(ref.medium_src or ref.medium)
    return f"{scene.digest}|{getattr(medium, 'spec', repr(medium))}"


def render_job(job: Job, threads: int | None = None):
    """Run the job's implementation: a `bssrdf_api.results.RenderResult`."""
    scene = job.load_scene()
    if job.impl in GROUND_TRUTH:
        from impl_mitsuba.ground_truth import render_ground_truth
        return render_ground_truth(scene, _medium(job.medium_src or job.medium), job.spp, job.derived_seed,
                                   cache_dir=None)  # a job renders: its time is measured
    profile = parse_profile(job.profile_src or job.profile)
    strategy = Strategy.parse(job.strategy)
    impl = implementation(job.impl, field="implementations")
    return impl.render(scene, profile, strategy, job.spp, job.derived_seed, threads=threads)


def read_reference(path: str | Path) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """A cached reference EXR: mean (H, W, 3), variance (or None for an exact image), mask (H, W)."""
    return split_channels(read_exr(path)[0])


def run_reference(ref: Reference, path: str) -> dict:
    """Compute a reference image into the cache at ``path`` (unless a readable one is there)."""
    start = time.perf_counter()
    try:
        if not readable_exr(path):
            scene = with_resolution(load_scene(ref.scene_src or ref.scene), ref.resolution)
            meta = {"kind": ref.kind, "identity": ref.identity, "scene_digest": scene.digest}
            if ref.kind == "exact":
                from reference.exact import exact_image
                mean, mask = exact_image(scene, parse_profile(ref.profile_src or ref.profile))
                channels = {c: mean[..., i] for i, c in enumerate("RGB")}
                channels["mask"] = np.asarray(mask, dtype=np.float32)
            else:
                from impl_mitsuba.ground_truth import render_ground_truth
                result = render_ground_truth(scene, _medium(ref.medium_src or ref.medium), ref.spp,
                                             ref.derived_seed, cache_dir=None)  # cached here, beside the store
                channels = result.channels()
                meta.update(spp=ref.spp, seed=ref.derived_seed, warnings=list(result.warnings))
            write_exr(path, channels, meta)
        return {"status": "ok", "error": None, "seconds": time.perf_counter() - start}
    except Exception as exc:  # noqa: BLE001 - recorded with every job that needs this reference
        return {"status": "failed", "error": f"reference {ref.identity}: {describe_error(exc)}",
                "seconds": time.perf_counter() - start}


def run_job(job: Job, image_path: str, reference_path: str | None, threads: int | None = None) -> dict:
    """Render one job, write its EXR (atomically) and return its outcome with metrics.

    Returns
    -------
    dict
        ``status`` ('ok' | 'failed'), ``error``, ``seconds``, ``probe_rays``,
        ``image_sha256``, ``exact_sha256``, ``warnings``, ``metrics``, ``finished_at``.
    """
    start = time.perf_counter()
    try:
        result = render_job(job, threads)
        meta = {"job_key": job.key, "impl": job.impl, "scene": job.scene, "profile": job.profile,
                "strategy": job.strategy, "medium": job.medium, "spp": job.spp, "seed": job.derived_seed,
                "python": sys.version.split()[0]}
        write_exr(image_path, result.channels(), meta)
        ref_mean = ref_var = None
        mask = np.asarray(result.mask, dtype=bool)
        exact_sha = None
        if reference_path is not None:
            ref_mean, ref_var, ref_mask = read_reference(reference_path)
            if ref_mean.shape != result.mean.shape:
                raise ValueError(f"reference is {ref_mean.shape}, image is {result.mean.shape}")
            mask = mask & ref_mask
            exact_sha = file_sha256(reference_path)
        metrics = job_metrics(result, ref_mean, mask, ref_var)
        return {"status": "ok", "error": None, "seconds": float(result.seconds), "probe_rays": int(result.probe_rays),
                "image_sha256": file_sha256(image_path), "exact_sha256": exact_sha,
                "warnings": list(result.warnings), "metrics": metrics, "finished_at": _now()}
    except Exception as exc:  # noqa: BLE001 - a failing job is recorded, the others go on
        return failed_outcome(describe_error(exc), time.perf_counter() - start)


def failed_outcome(error: str, seconds: float = math.nan) -> dict:
    return {"status": "failed", "error": error, "seconds": seconds, "probe_rays": None, "image_sha256": None,
            "exact_sha256": None, "warnings": [], "metrics": {}, "finished_at": _now()}
