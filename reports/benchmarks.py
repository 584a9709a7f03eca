"""pytest-benchmark results saved with ``--benchmark-autosave`` (JSON under ``.benchmarks/<machine>/``)."""

from __future__ import annotations

import json
from pathlib import Path


def load_benchmark_files(root) -> list[tuple[Path, dict]]:
    """Every readable benchmark JSON under ``root``, oldest first (by its ``datetime``); [] if none."""
    root = Path(root)
    found = []
    for path in sorted(root.glob("*/*.json")) if root.is_dir() else []:
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and isinstance(doc.get("benchmarks"), list):
            found.append((path, doc))
    return sorted(found, key=lambda item: (str(item[1].get("datetime", "")), item[0].name))
