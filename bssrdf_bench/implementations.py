"""Monte Carlo implementations by name; each module offers `estimate_point` and `render`."""

from __future__ import annotations

import importlib

from suites.errors import InputError

IMPLEMENTATIONS = {"reference": "reference.render", "embree": "impl_numpy.render"}


def implementation(name: str):
    """The module implementing `name` (``reference`` or ``embree``)."""
    if name not in IMPLEMENTATIONS:
        raise InputError("--impl", f"must be one of {', '.join(IMPLEMENTATIONS)}, got {name!r}")
    return importlib.import_module(IMPLEMENTATIONS[name])
