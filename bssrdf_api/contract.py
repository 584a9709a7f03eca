"""The render contract, checked: what every implementation (built-in or plug-in) must hand back.

``render(scene, profile, strategy, spp, seed, progress=False, threads=None)``
returns a `bssrdf_api.results.RenderResult` whose

- ``mean`` and ``var`` are (H, W, 3) arrays, (W, H) the scene camera's resolution;
- ``mask`` is (H, W); ``cov`` and ``m3``, if given, (H, W, 3); ``batches``, if given, (H, W, B, 3);
- ``var`` (variance of the mean) is >= 0 or +inf (one sample), never NaN, wherever the mean
  is finite (a NaN mean is the estimator's own result: the metrics count it as ``nan_count``);
- ``spp``, ``seconds``, ``probe_rays`` are numbers.

`render_checked` runs an implementation under it: whatever the call raises, and
any broken rule, becomes a `ContractError` naming the implementation, so that
the runner records a failed job with that message (docs/plugins.md).
"""

from __future__ import annotations

import numbers
import traceback
from pathlib import Path

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.results import RenderResult


class ContractError(RuntimeError):
    """An implementation raised, or returned something the render contract does not allow."""


def _where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    return f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""


def check_result(name: str, result, resolution: tuple[int, int]) -> RenderResult:
    """`result` if it keeps the contract for a camera of ``resolution`` (W, H), else a ContractError."""
    def broken(problem: str) -> ContractError:
        return ContractError(f"implementation {name!r} broke the render contract: {problem}")

    if not isinstance(result, RenderResult):
        raise broken(f"returned {type(result).__name__}, not bssrdf_api.results.RenderResult")
    w, h = resolution
    for field, shape in (("mean", (h, w, 3)), ("var", (h, w, 3)), ("mask", (h, w))):
        value = np.asarray(getattr(result, field))
        if value.shape != shape:
            raise broken(f"{field} has shape {value.shape}, the camera needs {shape}")
        if not np.issubdtype(value.dtype, np.number) and value.dtype != bool:
            raise broken(f"{field} holds {value.dtype}, not numbers")
    for field in ("cov", "m3"):
        value = getattr(result, field, None)
        if value is not None and np.shape(value) != (h, w, 3):
            raise broken(f"{field} has shape {np.shape(value)}, the camera needs {(h, w, 3)}")
    batches = None if result.batches is None else np.shape(result.batches)
    if batches is not None and (len(batches) != 4 or batches[:2] != (h, w) or batches[3] != 3):
        raise broken(f"batches has shape {batches}, the camera needs ({h}, {w}, B, 3)")
    for field in ("spp", "seconds", "probe_rays"):
        if not isinstance(getattr(result, field), numbers.Real):
            raise broken(f"{field} is {getattr(result, field)!r}, not a number")
    mean, var = np.asarray(result.mean, dtype=np.float64), np.asarray(result.var, dtype=np.float64)
    finite = np.isfinite(mean)
    if np.isnan(var[finite]).any():
        raise broken(f"{int(np.isnan(var[finite]).sum())} variances are NaN where the mean is finite")
    if (var[finite] < 0).any():
        raise broken(f"{int((var[finite] < 0).sum())} variances are negative (min {var[finite].min():.3g})")
    return result


def render_checked(name: str, impl, scene, profile, strategy, spp: int, seed: int,
                   threads: int | None = None, progress: bool = False, params: dict | None = None) -> RenderResult:
    """``impl.render(...)`` under the contract. An InputError (the implementation refusing an input,
    naming the limit) passes through as it is; every other failure is a ContractError naming `name`.

    ``params`` (a job's implementation parameters, e.g. the point cloud's spacing) go to ``render`` as
    keywords; a strategy that names the one implementation rendering it (``strategy.renderer``) is
    refused on any other."""
    renderer = getattr(strategy, "renderer", None)
    if renderer is not None and renderer != name:
        raise InputError("strategy", f"{strategy.name!r} is rendered by implementation {renderer!r} only, not {name!r}")
    try:
        result = impl.render(scene, profile, strategy, spp, seed, progress=progress, threads=threads,
                             **(params or {}))
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - the implementation's error, recorded with its name
        raise ContractError(f"implementation {name!r} raised {type(exc).__name__}: {exc}{_where(exc)}") from exc
    return check_result(name, result, scene.camera.resolution)
