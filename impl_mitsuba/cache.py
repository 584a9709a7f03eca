"""Content-addressed store of ground-truth renders: one EXR per key.

The key is the SHA-256 of everything that decides the image (scene digest,
medium spec, spp or the target precision and its cap, seed, variant,
versions with the cache format, depth, roulette, margin, strip mode); the file is
``<cache_dir>/<key>.exr``. Files are written atomically (`bssrdf_api.exr`), so a
render interrupted by Ctrl-C leaves nothing behind; a file that cannot be read
is treated as missing and rendered again.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path


from bssrdf_api.exr import read_exr, split_channels, write_exr
from bssrdf_api.results import RenderResult
from bssrdf_api.errors import InputError

CACHE_ENV = "BSSRDF_BENCH_CACHE_DIR"
DEFAULT_CACHE_DIR = Path("results/cache/ground_truth")


def default_cache_dir() -> Path:
    """``$BSSRDF_BENCH_CACHE_DIR`` if set, else ``results/cache/ground_truth`` (relative to the cwd)."""
    return Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE_DIR)


def cache_key(fields: dict) -> str:
    """SHA-256 of the JSON of `fields` (sorted keys)."""
    text = json.dumps(fields, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def cache_path(cache_dir: str | Path, key: str) -> Path:
    return Path(cache_dir) / f"{key}.exr"


def load_cached(path: Path, key: str) -> RenderResult | None:
    """The cached render at `path` if it exists, reads, and carries `key`; else None."""
    if not path.is_file():
        return None
    try:
        channels, meta = read_exr(path)
    except InputError:
        return None
    if meta.get("cache_key") != key:
        return None
    return result_from_exr(channels, meta)


def result_from_exr(channels: dict, meta: dict) -> RenderResult:
    mean, var, mask = split_channels(channels)
    return RenderResult(mean=mean, var=var, mask=mask, spp=int(meta["spp"]),
                        seconds=float(meta.get("seconds", 0.0)), probe_rays=int(meta.get("camera_rays", 0)),
                        warnings=tuple(meta.get("warnings", ())), extra=dict(meta))


def store(path: Path, result: RenderResult, metadata: dict) -> None:
    write_exr(path, result.channels(), metadata)
