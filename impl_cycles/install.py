"""Where bpy lives, and whether it can run here.

bpy 5.0.1 (Blender as a Python module) has wheels for Python 3.11 only and pins numpy < 2, which the
harness's own packages (pandas 3) cannot share: it is installed apart, into ``<venv>/bpy`` by
``make`` (or the directory ``BSSRDF_BENCH_BPY`` names), and runs in a child process whose path holds
that directory and the standard library only (`impl_cycles.process`).
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

BPY_VERSION = "5.0.1"
BPY_PYTHON = (3, 11)


def bpy_dir() -> Path:
    """The directory bpy is installed in (``pip install --target``)."""
    return Path(os.environ.get("BSSRDF_BENCH_BPY") or Path(sys.prefix) / "bpy")


def install_command() -> str:
    return f"{sys.executable} -m pip install --target {bpy_dir()} bpy=={BPY_VERSION}"


def child_command(*args: str) -> list[str]:
    """``python -S -c ...`` that puts `bpy_dir` first on the path and runs the child with `args`."""
    child = Path(__file__).with_name("child.py")
    boot = (f"import sys, runpy; sys.path.insert(0, {str(bpy_dir())!r}); sys.argv = [{str(child)!r}] + sys.argv[1:]; "
            f"runpy.run_path({str(child)!r}, run_name='__main__')")
    return [sys.executable, "-S", "-c", boot, *args]


@functools.cache
def unavailable() -> str | None:
    """Why Cycles cannot run here (None when it can): the Python version, bpy missing, or its import failing."""
    if sys.version_info[:2] != BPY_PYTHON:
        return (f"bpy {BPY_VERSION} has wheels for Python {'.'.join(map(str, BPY_PYTHON))} only, "
                f"this is {sys.version_info.major}.{sys.version_info.minor}")
    if not (bpy_dir() / "bpy").is_dir():
        return f"bpy is not installed in {bpy_dir()} (install it with: {install_command()})"
    probe = subprocess.run(child_command("--probe"), capture_output=True, text=True, timeout=120)
    if probe.returncode != 0:
        last = (probe.stderr.strip().splitlines() or ["no output"])[-1]
        return f"bpy in {bpy_dir()} does not import: {last}"
    return None
