"""A real results store for the report tests: Monte Carlo estimates of a known image.

Each job estimates a known image ``exact`` (smooth, on a disk-shaped object)
with ``spp`` samples per pixel of ``exact · X``, ``X ~ Gamma(k, 1/k)`` (mean 1,
variance ``1/k``: heavy-tailed for small ``k``, like BSSRDF probe estimates),
one draw shared by the three channels (they share samples, as a renderer's
do). The per-pixel mean and the variance of the mean go to EXR exactly as
`bssrdf_api.results.RenderResult` writes them, the metrics through
`metrics.job.job_metrics`, the rows through the real `suites.store.Store`.
A strategy named ``normal/...`` is darkened by 30% on the right quarter of the
object (the bias of axis ``normal`` at edges, SPEC §3). ``variance_factor``
scales the variance of ``X`` keeping its mean: an injected variance regression.
"""

from __future__ import annotations

import zlib

import numpy as np

from bssrdf_api.exr import write_exr
from bssrdf_api.results import RenderResult
from metrics.job import job_metrics
from suites.jobs import Job
from suites.runner import image_path
from suites.store import Store

SIZE = 24
SHAPE_K = 2.0  # Gamma shape of the per-sample weight X: variance 1/k


def exact_image(size: int = SIZE) -> tuple[np.ndarray, np.ndarray]:
    """A lit disk: (H, W, 3) radiance falling off to the right, and its mask."""
    y, x = np.mgrid[0:size, 0:size] + 0.5
    u, v = 2 * x / size - 1, 2 * y / size - 1
    mask = u * u + v * v < 0.9
    shade = np.clip(0.55 - 0.45 * u, 0, None) * mask
    return shade[..., None] * np.array([0.9, 0.55, 0.35]), mask


def render(exact, mask, spp, rng, variance_factor=1.0, darken=False) -> RenderResult:
    """Per-pixel mean and variance of the mean of ``spp`` samples of ``exact · X``."""
    k = SHAPE_K / variance_factor
    x = rng.gamma(k, 1.0 / k, size=exact.shape[:2] + (spp,))
    target = exact.copy()
    if darken:
        target[:, 3 * exact.shape[1] // 4:] *= 0.7
    samples = target[..., None, :] * x[..., None]
    mean = samples.mean(axis=2) * mask[..., None]
    var = samples.var(axis=2, ddof=1) / spp * mask[..., None]
    return RenderResult(mean=mean, var=var, mask=mask, spp=spp, seconds=1e-3 * spp * (1 + 0.05 * rng.random()),
                        probe_rays=spp * int(mask.sum()) * 3)


def add_run(store: Store, run_id: str, seed: int, scenes=("sphere", "corner"), suite="nightly",
            spps=(4, 16, 64), variance_factor=None, started_at=None, commit="0123456789abcdef",
            strategies=("normal/mis/all", "mis-uniform/mis/all"), failed=()):
    """One run of the fixture suite: scene × {reference, embree} × strategies × spp.

    ``variance_factor``: ``{(impl, strategy): factor}`` to inject variance changes; a strategy
    starting with ``normal`` or ``pbrt`` is biased. ``failed``: ``(scene, impl, strategy, error)``
    jobs recorded as failed.
    """
    store.start_run(run_id, suite, "digest", {"git_commit": commit, "git_dirty": 0, "versions": {},
                                             "machine": {"node": "test", "cpus": 2}, "mitsuba_variant": None,
                                             "mitsuba_variant_reason": "no mitsuba jobs"})
    if started_at is not None:
        store._write([("UPDATE runs SET started_at = ? WHERE run_id = ?", (started_at, run_id))])
    exact, mask = exact_image()
    for scene in scenes:
        ref_path = f"cache/exact/{zlib.crc32(scene.encode()):08x}.exr"
        write_exr(store.root / ref_path, {**{c: exact[..., i] for i, c in enumerate("RGB")},
                                          "mask": mask.astype(np.float32)}, {"kind": "exact"})
        for impl in ("reference", "embree"):
            for strategy in strategies:
                for spp in spps:
                    job = Job(impl=impl, scene=scene, spp=spp, seed=0, profile="skin", strategy=strategy)
                    rng = np.random.default_rng([seed, zlib.crc32(job.key.encode())])
                    factor = (variance_factor or {}).get((impl, strategy), 1.0)
                    result = render(exact, mask, spp, rng, factor, darken=strategy.startswith(("normal", "pbrt")))
                    path = image_path(run_id, job)
                    write_exr(store.root / path, result.channels(), {"job_key": job.key})
                    store.add_job(run_id, {
                        "job_key": job.key, "scene": scene, "profile": "skin", "medium": None, "impl": impl,
                        "strategy": strategy, "spp": spp, "seed": 0, "params": job.params, "status": "ok",
                        "error": None, "seconds": result.seconds, "probe_rays": result.probe_rays,
                        "image_path": path, "exact_path": ref_path, "warnings": []},
                        job_metrics(result, exact, mask))
    for scene, impl, strategy, error in failed:
        job = Job(impl=impl, scene=scene, spp=spps[-1], seed=0, profile="skin", strategy=strategy)
        store.add_job(run_id, {"job_key": job.key, "scene": scene, "profile": "skin", "impl": impl, "strategy": strategy,
                               "spp": job.spp, "seed": 0, "params": job.params, "status": "failed", "error": error,
                               "seconds": 0.0, "warnings": []}, {})
    store.set_run_status(run_id, "complete", ended=True)


def test_fixture_estimator_is_unbiased_with_the_stated_variance():
    """The fixture's estimate averages to the exact image and its variance of the mean is Var(X)·exact²/spp.

    Over 64 pixels × 4096 samples the relative error of both is below 3% (about 5 standard errors).
    A fixture with a wrong mean or variance would make every report test meaningless.
    """
    exact, mask = exact_image(8)
    r = render(exact, mask, 4096, np.random.default_rng(1))
    inside = mask & (exact[..., 0] > 0)
    assert np.allclose(r.mean[inside], exact[inside], rtol=0.03)
    expected = exact[inside] ** 2 / SHAPE_K / 4096
    assert abs(r.var[inside].mean() / expected.mean() - 1) < 0.03
