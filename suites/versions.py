"""The code a worker runs: the versions that must match the client's for results to be reproducible.

A run compares each worker's `code_versions()` with its own before it submits
a job (`suites.executors.DaskPool`); results computed by other code would sit
in the store beside results they cannot be compared with.
"""

from __future__ import annotations

import functools
from importlib import metadata

from suites.jobs import _code_version

CHECKED_PACKAGES = ("bssrdf-bench", "numpy", "embreex", "mitsuba")


def code_versions() -> dict[str, str | None]:
    """The installed versions of `CHECKED_PACKAGES` (None where one is missing) and
    ``reference code``: the package version and the hash of the code that computes
    reference images (`suites.jobs._code_version`, cached there). The package versions are read
    once per process: the code it has loaded (a package upgraded on disk meanwhile is not what it runs)."""
    return {**_package_versions(), "reference code": _code_version()}


@functools.cache
def _package_versions() -> dict[str, str | None]:
    versions = {}
    for name in CHECKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def version_difference(theirs: dict, ours: dict) -> str | None:
    """``'numpy 2.0.1 (here 2.1.3)'`` for every entry that differs, or None when all match."""
    diffs = [f"{name} {theirs.get(name)} (here {ours[name]})" for name in ours if theirs.get(name) != ours[name]]
    return ", ".join(diffs) or None
