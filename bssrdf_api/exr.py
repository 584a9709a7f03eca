"""OpenEXR files for images: float32 channels plus string metadata, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenEXR

from bssrdf_api.errors import InputError
from bssrdf_api.files import atomic_write

METADATA_KEY = "bssrdf_bench"


def write_exr(path: str | Path, channels: dict[str, np.ndarray], metadata: dict) -> None:
    """Write float32 ``channels`` (all H x W) and JSON ``metadata`` to ``path`` atomically."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              METADATA_KEY: json.dumps(metadata, sort_keys=True, default=str)}
    data = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}

    def write(tmp):
        with OpenEXR.File(header, data) as f:
            f.write(tmp)

    atomic_write(path, write)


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


def readable_exr(path: str | Path) -> bool:
    """Whether `path` holds an EXR that reads (a cache entry that is missing or damaged does not)."""
    try:
        read_exr(path)
    except InputError:
        return False
    return True


def split_channels(channels: dict) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """The inverse of `RenderResult.channels`: mean (H, W, 3), variance of the mean (H, W, 3) and
    mask (H, W) bool, float64; each None when its channels are absent (an exact image has no variance)."""
    def rgb(prefix):
        names = [f"{prefix}{c}" for c in "RGB"]
        return np.stack([channels[n].astype(np.float64) for n in names], axis=-1) \
            if all(n in channels for n in names) else None

    return rgb(""), rgb("var."), channels["mask"] > 0.5 if "mask" in channels else None
