"""OpenEXR files for images: float32 channels plus string metadata, written atomically.

The layout of an image result (API 1.3), every channel H x W float32:

- ``R G B``: the per-pixel mean; ``var.R var.G var.B``: its variance (sample
  variance / spp); ``mask``: 1 where the camera sees the object;
- ``cov.RG cov.RB cov.GB`` (optional): the covariance of the mean between
  channel pairs (sample covariance / spp): one sample gives all three channels;
- ``m3.R m3.G m3.B`` (optional, API 1.2): the sum of the samples' cubed
  deviations from the pixel mean over spp^3 (their third central moment / spp^2,
  the scale of the mean's third cumulant): the bias test's skewness guard;
- ``batch.<b>.R/G/B`` for ``b = 0 .. BATCHES-1`` (optional): the mean of the
  pixel's samples that fall in batch ``b`` (rule and counts: bssrdf_api.batches),
  0 where the batch holds none of them. The bias test's replicas;
- ``flip`` (optional, API 1.3): not part of a `RenderResult`; the runner (and
  ``score --store``) adds it to a stored image compared with a reference: the
  HDR-FLIP map against that reference (metrics/flip.py), whose masked mean is
  the job's ``flip`` metric, 0 outside the mask. The report shows it rather
  than computing it again (`split_flip`).

The header key ``bssrdf_bench`` holds JSON metadata: the job's identity and,
optionally, ``tail`` (the image's largest samples, descending: bssrdf_api.tail),
``max_sample_ratio`` (the largest sample over its pixel's mean) and
``min_denominator`` (the smallest axis-MIS denominator reached).
`split_channels`, `split_covariance`, `split_third_moment`, `split_batches`, `split_flip` and
`split_tail` read them back; an image without them still reads (they give None).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenEXR

from bssrdf_api.errors import InputError
from bssrdf_api.files import atomic_write
from bssrdf_api.results import COV_CHANNELS, M3_CHANNELS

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
    if not Path(path).is_file():  # a cache miss: OpenEXR would print an error of its own on stderr
        return False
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


def split_covariance(channels: dict) -> np.ndarray | None:
    """The covariance of the mean between channels RG, RB, GB (H, W, 3) float64, or None without it."""
    return _stacked(channels, COV_CHANNELS)


def split_third_moment(channels: dict) -> np.ndarray | None:
    """The third moment channels ``m3.R/G/B`` (H, W, 3) float64, or None without them."""
    return _stacked(channels, M3_CHANNELS)


def _stacked(channels: dict, names) -> np.ndarray | None:
    """The channels `names` stacked on a last axis, float64, or None unless all are present."""
    return np.stack([channels[n].astype(np.float64) for n in names], axis=-1) \
        if all(n in channels for n in names) else None


def split_flip(channels: dict) -> np.ndarray | None:
    """The HDR-FLIP map ``flip`` (H, W) float64 a stored image may carry, or None without it."""
    return channels["flip"].astype(np.float64) if "flip" in channels else None


def split_batches(channels: dict) -> np.ndarray | None:
    """The batch means (H, W, B, 3) float64 written by `RenderResult.channels`, or None without them."""
    b = 0
    planes = []
    while all(f"batch.{b}.{c}" in channels for c in "RGB"):
        planes.append(np.stack([channels[f"batch.{b}.{c}"].astype(np.float64) for c in "RGB"], axis=-1))
        b += 1
    return np.stack(planes, axis=2) if planes else None


def split_tail(metadata: dict) -> dict:
    """The `RenderResult` fields ``tail``, ``max_sample_ratio`` and ``min_denominator`` from an image's
    metadata, each None when absent."""
    tail = metadata.get("tail")
    return {"tail": None if tail is None else np.asarray(tail, dtype=np.float64),
            "max_sample_ratio": metadata.get("max_sample_ratio"), "min_denominator": metadata.get("min_denominator")}
