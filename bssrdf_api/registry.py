"""Implementations by name: the built-ins and the plug-ins, found through entry points.

An implementation is a module (or any object) with

    render(scene, profile, strategy, spp, seed, progress=False, threads=None) -> RenderResult
    estimate_point(scene, profile, strategy, point, spp, seed) -> PointEstimate   (optional)

registered in the entry-point group ``bssrdf_bench.implementations`` (the
built-ins ``reference`` and ``embree`` are registered by this project's own
``pyproject.toml`` the same way). The Mitsuba ground truth takes a medium, not
a profile, and is not in the registry (``GROUND_TRUTH``). docs/plugins.md.
"""

from __future__ import annotations

import functools
from importlib import metadata

from bssrdf_api.errors import InputError

IMPLEMENTATIONS_GROUP = "bssrdf_bench.implementations"
STRATEGIES_GROUP = "bssrdf_bench.strategies"
GROUND_TRUTH = ("mitsuba",)


@functools.cache
def _entry_points(group: str) -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def implementation_names() -> tuple[str, ...]:
    """Every registered BSSRDF implementation, built-ins first."""
    names = _entry_points(IMPLEMENTATIONS_GROUP)
    builtins = [n for n in ("reference", "embree") if n in names]
    return tuple(builtins + sorted(set(names) - set(builtins)))


def implementation(name: str, field: str = "--impl"):
    """The implementation registered as `name`; an unknown name is an InputError listing the known ones."""
    points = _entry_points(IMPLEMENTATIONS_GROUP)
    if name not in points:
        raise InputError(field, f"must be one of {', '.join(implementation_names())}, got {name!r}")
    try:
        return points[name].load()
    except Exception as exc:  # noqa: BLE001 - a plug-in that does not import is the plug-in's fault
        raise InputError(field, f"implementation {name!r} ({points[name].value}) cannot be loaded: "
                                f"{type(exc).__name__}: {exc}") from None
