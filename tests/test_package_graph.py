"""The package graph runs one way (docs/ARCHITECTURE.md), read from every import statement with `ast`
(function-local imports included, so a cycle cannot hide inside a function):

    bssrdf_api → reference → impl_numpy | impl_mitsuba | impl_pointcloud | impl_cycles → metrics → suites → reports → bssrdf_bench → tools

A package imports only packages of lower layers; the implementations do not import each other.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"bssrdf_api": 0, "reference": 1, "impl_numpy": 2, "impl_mitsuba": 2, "impl_pointcloud": 2, "impl_cycles": 2,
          "metrics": 3, "suites": 4,
          "reports": 5, "bssrdf_bench": 6, "tools": 7}
THIRD_PARTY_HOMES = {"mitsuba": {"impl_mitsuba", "bssrdf_bench"}, "drjit": {"impl_mitsuba", "bssrdf_bench"}}


def modules() -> dict[str, Path]:
    """Every module of our packages by dotted name (a package by its ``__init__``)."""
    out = {}
    for package in LAYERS:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imported(path: Path) -> set[str]:
    """The absolute module names ``path`` imports: ``import a.b``, ``from a.b import c`` (``a.b`` and ``a.b.c``)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def module_edges() -> set[tuple[str, str]]:
    """``(importer, imported)`` for every import between two of our modules."""
    mods = modules()
    return {(m, n) for m, path in mods.items() for n in imported(path) if n in mods and n != m}


def top(module: str) -> str:
    return module.split(".")[0]


def test_bottom_layer_imports_nothing_of_ours():
    """`bssrdf_api` is the public API plug-ins build on: it imports no other package of the project."""
    assert sorted((a, b) for a, b in module_edges() if top(a) == "bssrdf_api" != top(b)) == []


def test_reference_imports_only_the_bottom_layer():
    """The executable specification depends on `bssrdf_api` alone."""
    outside = {(a, b) for a, b in module_edges() if top(a) == "reference" and top(b) not in ("reference", "bssrdf_api")}
    assert sorted(outside) == []


def test_every_import_goes_down_the_layers():
    """Across packages, an import goes to a lower layer only ; so no cycle between
    packages can form. Catches: `reference` taking a type from `suites`, the store importing the report."""
    up = sorted((a, b) for a, b in module_edges()
                if top(a) != top(b) and LAYERS[top(b)] >= LAYERS[top(a)])
    assert up == []
    packages = {(top(a), top(b)) for a, b in module_edges() if top(a) != top(b)}
    graphlib.TopologicalSorter({p: {b for a, b in packages if a == p} for p in LAYERS}).prepare()  # CycleError


def test_the_metrics_stage_imports_only_the_bottom_layer():
    """Metrics run in the worker before the store (SPEC §6): `metrics` reads images through `bssrdf_api`
    alone, so no stage of the pipeline reaches the store or the report through it."""
    outside = {(a, b) for a, b in module_edges() if top(a) == "metrics" and top(b) not in ("metrics", "bssrdf_api")}
    assert sorted(outside) == []


def test_no_cycle_between_modules():
    """No two modules import each other, directly or around a loop, even through a function-local import."""
    edges = module_edges()
    graph = {m: {b for a, b in edges if a == m} for m in modules()}
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError naming the loop


def test_mitsuba_is_reached_only_through_impl_mitsuba():
    """Only `impl_mitsuba` (and the CLI's measurement commands) import Mitsuba or Dr.Jit."""
    found = sorted((m, n) for m, path in modules().items() for n in imported(path)
                   if top(n) in THIRD_PARTY_HOMES and top(m) not in THIRD_PARTY_HOMES[top(n)])
    assert found == []
