"""What a worker process does: render a job or a reference image and compute the job's metrics.

These functions run on any executor (a local process, a Dask worker on
another machine). They read no file of the client's and write none: they
hand back what they computed (the EXR channels as stored, the metrics, the
timings) and the client writes the store, the images and the cache. They
catch every error and hand it back as an outcome, so that one failing job is
recorded and the others go on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import platform
import sys
import tempfile
import time
import tomllib
import traceback
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from bssrdf_api.registry import GROUND_TRUTH, implementation
from bssrdf_api.contract import render_checked
from bssrdf_api.exr import split_channels
from reference.profile import parse_profile
from reference.strategy import Strategy
from metrics.job import job_metrics_and_maps
from suites.jobs import OWN_SAMPLER, Job, Reference
from suites.versions import code_versions
from bssrdf_api.scene import load_scene


INPUT_FIELDS = ("scene_src", "profile_src", "medium_src")  # the files a job or a reference may read
SCENE_MESH = "scene_mesh"  # the mesh file a scene file names: (its path as written, its bytes)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def describe_error(exc: BaseException) -> str:
    """One line: the exception and where it was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def computed_by() -> dict:
    """Which worker computed an outcome (its Dask address, or the host and process) and with which
    code (`suites.versions.code_versions`), for the client to check."""
    worker = f"{platform.node()} process {os.getpid()}"
    if "distributed" in sys.modules:  # a Dask worker has imported it; a pool process need not
        from distributed import get_worker
        try:
            worker = get_worker().address
        except ValueError:  # not in a Dask worker
            pass
    return {"worker": worker, "versions": code_versions()}


def _medium(spec_or_path: str):
    from impl_mitsuba.medium import parse_medium
    return parse_medium(spec_or_path)


def reference_content(ref: Reference) -> str:
    """What a reference image depends on: the scene's digest and the profile's spec or the medium."""
    scene = load_scene(ref.scene_src or ref.scene).with_resolution(ref.resolution)
    if ref.kind == "exact":
        return f"{scene.digest}|{parse_profile(ref.profile_src or ref.profile).spec}"
    if ref.kind == "converged":
        return f"{scene.digest}|{parse_profile(ref.profile_src or ref.profile).spec}|{ref.impl}|{ref.strategy}"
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
    strategy = None if job.impl in OWN_SAMPLER else Strategy.parse(job.strategy)
    impl = implementation(job.impl, field="implementations")
    return render_checked(job.impl, impl, scene, profile, strategy, job.spp, job.derived_seed, threads,
                          params=dict(job.impl_params))


def input_files(item: Job | Reference) -> dict[str, str]:
    """The text of the files ``item`` reads (scene, profile or medium TOML), by field, read where the
    suite was loaded, to travel with its task. A file that cannot be read is left out: the task then
    fails on it and names it."""
    texts = {}
    for name in INPUT_FIELDS:
        path = getattr(item, name)
        try:
            texts[name] = Path(path).read_text() if path and Path(path).is_file() else None
        except (OSError, UnicodeDecodeError):
            texts[name] = None
    if texts.get("scene_src") is not None:
        texts[SCENE_MESH] = _scene_mesh(Path(item.scene_src), texts["scene_src"])
    return {name: text for name, text in texts.items() if text is not None}


def _scene_mesh(scene_path: Path, text: str) -> tuple[str, bytes] | None:
    """The mesh file a scene file's object names by a relative ``path``, as written, and its bytes
    (None when it names none, or an absolute path: that one is read where the job runs)."""
    try:
        obj = tomllib.loads(text).get("object")
    except tomllib.TOMLDecodeError:
        return None
    where = obj.get("path") if isinstance(obj, dict) else None
    if not isinstance(where, str) or Path(where).is_absolute():
        return None
    try:
        return where, (scene_path.resolve().parent / where).read_bytes()
    except OSError:
        return None


@contextlib.contextmanager
def local_inputs(item: Job | Reference, inputs: dict[str, str]):
    """``item`` reading its input files from copies of ``inputs`` in a temporary folder of this process
    (removed on exit), a scene's mesh file where its relative path puts it; the identity, the key and
    the seed do not depend on where the files are."""
    if not inputs:
        yield item
        return
    with tempfile.TemporaryDirectory(prefix="bssrdf-bench-inputs-") as folder:
        local = {}
        mesh = inputs.get(SCENE_MESH)
        for name, text in inputs.items():
            if name == SCENE_MESH:
                continue
            base = Path(folder, name)
            if name == "scene_src" and mesh is not None:  # deep enough that the mesh's ../ stay inside
                base = base.joinpath(*["up"] * Path(mesh[0]).parts.count(".."))
            path = base / Path(getattr(item, name)).name
            path.parent.mkdir(parents=True)
            path.write_text(text)
            local[name] = str(path)
            if name == "scene_src" and mesh is not None:
                target = Path(os.path.normpath(path.parent / mesh[0]))
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(mesh[1])
        yield dataclasses.replace(item, **local)


def stored(channels: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The channels as an EXR stores them (float32, contiguous): what travels to the client, and what
    a job compares with, whether its reference was just computed or read from the cache."""
    return {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}


def compute_reference(ref: Reference, inputs: dict[str, str]) -> dict:
    """Compute a reference image (exact, or a ground truth) for the client to cache; ``inputs`` are
    its `input_files`.

    Returns
    -------
    dict
        ``status`` ('ok' | 'failed'), ``error``, ``seconds``, `computed_by`, and when ok
        ``channels`` (`stored`) and ``metadata`` (for the EXR header).
    """
    start = time.perf_counter()
    try:
        with local_inputs(ref, inputs) as local:
            return _reference_outcome(local, start)
    except Exception as exc:  # noqa: BLE001 - recorded with every job that needs this reference
        return {"status": "failed", "error": f"reference {ref.identity}: {describe_error(exc)}",
                "seconds": time.perf_counter() - start, **computed_by()}


def _reference_outcome(ref: Reference, start: float) -> dict:
    scene = load_scene(ref.scene_src or ref.scene).with_resolution(ref.resolution)
    meta = {"kind": ref.kind, "identity": ref.identity, "scene_digest": scene.digest}
    if ref.kind == "exact":
        from reference.exact import exact_image
        mean, mask = exact_image(scene, parse_profile(ref.profile_src or ref.profile))
        channels = {c: mean[..., i] for i, c in enumerate("RGB")}
        channels["mask"] = np.asarray(mask, dtype=np.float32)
    elif ref.kind == "converged":  # an unbiased render at many spp: its variance goes into the bias test
        impl = implementation(ref.impl, field="converged_impl")
        result = render_checked(ref.impl, impl, scene, parse_profile(ref.profile_src or ref.profile),
                                Strategy.parse(ref.strategy), ref.spp, ref.derived_seed, None)
        channels = {name: result.channels()[name] for name in ("R", "G", "B", "var.R", "var.G", "var.B", "mask")}
        meta.update(spp=result.spp, strategy=ref.strategy, impl=ref.impl, seed=ref.derived_seed,
                    warnings=list(result.warnings))
    else:
        from impl_mitsuba.ground_truth import render_ground_truth
        result = render_ground_truth(scene, _medium(ref.medium_src or ref.medium), ref.spp, ref.derived_seed,
                                     cache_dir=None, target_stderr=ref.target_stderr)  # the client caches it
        channels = result.channels()
        meta.update(spp=result.spp, target_stderr=ref.target_stderr, seed=ref.derived_seed,
                    warnings=list(result.warnings))
    return {"status": "ok", "error": None, "seconds": time.perf_counter() - start,
            "channels": stored(channels), "metadata": meta, **computed_by()}


def run_job(job: Job, inputs: dict[str, str], reference: dict[str, np.ndarray] | None,
            threads: int | None = None) -> dict:
    """Render one job and compute its metrics against ``reference`` (the `stored` channels of its
    reference image, or None); ``inputs`` are its `input_files`.

    Returns
    -------
    dict
        ``status`` ('ok' | 'failed'), ``error``, ``seconds``, ``probe_rays``, ``warnings``,
        ``metrics``, ``finished_at``, `computed_by`, and when ok ``channels`` (every channel of
        `RenderResult.channels` and the comparison maps of `job_metrics_and_maps`, `stored`) and
        ``metadata`` (for the EXR header).
    """
    start = time.perf_counter()
    try:
        with local_inputs(job, inputs) as local:
            result = render_job(local, threads)
        meta = {"job_key": job.key, "impl": job.impl, "scene": job.scene, "profile": job.profile,
                "strategy": job.strategy, "medium": job.medium, "spp": job.spp, "seed": job.derived_seed,
                "python": sys.version.split()[0], **result.metadata()}
        ref_mean = ref_var = None
        mask = np.asarray(result.mask, dtype=bool)
        if reference is not None:
            ref_mean, ref_var, ref_mask = split_channels(reference)
            if ref_mean.shape != result.mean.shape:
                raise ValueError(f"reference is {ref_mean.shape}, image is {result.mean.shape}")
            mask = mask & ref_mask
        metrics, maps = job_metrics_and_maps(result, ref_mean, mask, ref_var)
        return {"status": "ok", "error": None, "seconds": float(result.seconds), "probe_rays": int(result.probe_rays),
                "warnings": list(result.warnings), "metrics": metrics, "finished_at": _now(),
                "channels": stored({**result.channels(), **maps}), "metadata": meta, **computed_by()}
    except Exception as exc:  # noqa: BLE001 - a failing job is recorded, the others go on
        return {**failed_outcome(describe_error(exc), time.perf_counter() - start), **computed_by()}


def failed_outcome(error: str, seconds: float = math.nan) -> dict:
    return {"status": "failed", "error": error, "seconds": seconds, "probe_rays": None, "warnings": [],
            "metrics": {}, "finished_at": _now()}
