"""Plug-ins registered for a test: a ``.dist-info`` with ``entry_points.txt`` on the path.

`importlib.metadata` finds a distribution by its ``*.dist-info`` folder on
``sys.path``, so a temporary folder holding one registers entry points for a
subprocess (through ``PYTHONPATH``) or for this process (``sys.path``) exactly
as ``pip install`` would, without touching the virtual environment (whose
setuptools 65 has no ``bdist_wheel``, so pip cannot build the example offline).
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "plugin-sampler"
# the entry points the example package's pyproject.toml declares, as pip would write them
EXAMPLE_STRATEGIES = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]["entry-points"]


def register(site: Path, name: str, entry_points: dict[str, dict[str, str]]) -> Path:
    """Write ``site/NAME-0.dist-info`` declaring `entry_points` ({group: {name: "module:attr"}})."""
    info = site / f"{name.replace('-', '_')}-0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0\n")
    lines = [f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in points.items())
             for group, points in entry_points.items()]
    (info / "entry_points.txt").write_text("\n".join(lines))
    return site


def example_site(tmp_path: Path) -> Path:
    """The example package's strategies registered in a fresh folder (its code stays in examples/)."""
    return register(tmp_path / "site", "plugin-sampler", EXAMPLE_STRATEGIES)


def env_with(*paths: Path) -> dict[str, str]:
    """This process's environment with `paths` first on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(p) for p in paths] + [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env
