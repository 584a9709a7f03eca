"""OpenEXR files for images: float32 channels plus string metadata, written atomically.

A file is written to a temporary name beside its destination and renamed into
place, so an interrupted write (Ctrl-C, SIGKILL) never leaves a half file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR

from suites.errors import InputError

METADATA_KEY = "bssrdf_bench"


def write_exr(path: str | Path, channels: dict[str, np.ndarray], metadata: dict) -> None:
    """Write float32 ``channels`` (all H x W) and JSON ``metadata`` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              METADATA_KEY: json.dumps(metadata, sort_keys=True, default=str)}
    data = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp.exr", dir=path.parent)
    os.close(fd)
    try:
        with OpenEXR.File(header, data) as f:
            f.write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_exr(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read every channel (float32 H x W arrays) and the metadata written by `write_exr`."""
    path = Path(path)
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            raw = f.header().get(METADATA_KEY, "{}")  # the header is cleared when the file closes
            channels = {name: np.array(ch.pixels, dtype=np.float32) for name, ch in f.channels().items()}
    except Exception as exc:  # OpenEXR raises bare RuntimeError/OSError for corrupt files
        raise InputError(f"EXR {path}", f"cannot be read ({exc})") from None
    if isinstance(raw, bytes):
        raw = raw.decode()
    return channels, json.loads(raw)
