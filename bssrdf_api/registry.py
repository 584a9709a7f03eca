"""Implementations by name: the built-ins and the plug-ins, found through entry points.

Two entry-point groups (docs/plugins.md):

- ``bssrdf_bench.implementations``: a module (or any object) with

      render(scene, profile, strategy, spp, seed, progress=False, threads=None) -> RenderResult
      estimate_point(scene, profile, strategy, point, spp, seed) -> PointEstimate   (optional)

  The built-ins ``reference``, ``embree``, ``point-cloud`` and ``cycles`` are registered by this
  project's own ``pyproject.toml`` the same way.
- ``bssrdf_bench.strategies``: a strategy hook (``sample_probes``, ``weigh``,
  optionally ``select``) that the fast path hosts (``STRATEGY_HOST``): the
  entry point's name becomes an implementation that renders with Embree's
  geometry, multi-hit probes and shadow rays and the hook's sampling.

The Mitsuba ground truth takes a medium, not a profile, and is not in the
registry (``GROUND_TRUTH``). A name taken in both groups is refused.
"""

from __future__ import annotations

import functools
import importlib
from importlib import metadata

from bssrdf_api.errors import InputError

IMPLEMENTATIONS_GROUP = "bssrdf_bench.implementations"
STRATEGIES_GROUP = "bssrdf_bench.strategies"
STRATEGY_HOST = "impl_numpy.plugin_strategy"  # imported by name: this layer imports nothing of ours
GROUND_TRUTH = ("mitsuba",)
BUILTINS = ("reference", "embree", "point-cloud", "cycles")


@functools.cache
def _entry_points(group: str) -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def implementation_names() -> tuple[str, ...]:
    """Every registered BSSRDF implementation, built-ins first, then plug-ins and strategy hooks."""
    names = set(_entry_points(IMPLEMENTATIONS_GROUP)) | set(_entry_points(STRATEGIES_GROUP))
    builtins = [n for n in BUILTINS if n in names]
    return tuple(builtins + sorted(names - set(builtins)))


def _load(point: metadata.EntryPoint, field: str):
    try:
        return point.load()
    except Exception as exc:  # noqa: BLE001 - a plug-in that does not import is the plug-in's fault
        raise InputError(field, f"plug-in {point.name!r} ({point.value}) cannot be loaded: "
                                f"{type(exc).__name__}: {exc}") from None


def implementation(name: str, field: str = "--impl"):
    """The implementation registered as `name`; an unknown name is an InputError listing the known ones.

    A strategy hook comes back wrapped by the fast path (`STRATEGY_HOST`.``StrategyImplementation``).
    """
    full, hooks = _entry_points(IMPLEMENTATIONS_GROUP), _entry_points(STRATEGIES_GROUP)
    if name in full and name in hooks:
        raise InputError(field, f"{name!r} is registered both as an implementation ({full[name].value}) "
                                f"and as a strategy ({hooks[name].value}); rename one")
    if name in full:
        return _load(full[name], field)
    if name in hooks:
        host = importlib.import_module(STRATEGY_HOST)
        try:
            return host.StrategyImplementation(name, _load(hooks[name], field))
        except TypeError as exc:
            raise InputError(field, str(exc)) from None
    raise InputError(field, f"must be one of {', '.join(implementation_names())}, got {name!r}")
