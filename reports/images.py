"""Per-pixel maps of one job for the report: what each grid panel shows, as numbers.

The report ships these maps as float32 arrays and the page colours them
(so exposure and zoom change without a round trip); the colour maps are
matplotlib's tables, sent to the page from here, so the colour bars (PNG,
written here) and the panels use the same colours.
"""

from __future__ import annotations

import base64
import functools
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from PIL import Image
from scipy import stats

from bssrdf_api.exr import read_exr, split_batches, split_channels, split_flip
from metrics.constant import constant_bound, constant_off, constant_pixels
from metrics.job import RELMSE_EPSILON, t_testable
from metrics.sidak import sidak_level

RELATIVE_EPS = RELMSE_EPSILON  # the error map's eps is relMSE's (SPEC §6)

# The page's colour maps by the names the page uses: matplotlib's tables, exactly. Variance:
# viridis (perceptually uniform); signed error: ColorBrewer RdBu reversed (negative blue, positive red).
COLOUR_MAPS = {"viridis": "viridis", "rdbu": "RdBu_r", "magma": "magma"}
TABLE_SIZE = 256  # entries of each table (matplotlib's own size for both maps)


def colour_table(name: str) -> np.ndarray:
    """The ``(TABLE_SIZE, 3)`` uint8 table of the page's colour map ``name`` (`COLOUR_MAPS`).

    Entry ``i`` is matplotlib's colour for ``t = i / (TABLE_SIZE - 1)``; for maps of 256 entries that
    is each entry of matplotlib's own table. The page looks ``t`` up as matplotlib does, at entry
    ``min(floor(t · TABLE_SIZE), TABLE_SIZE - 1)``.
    """
    rgba = colormaps[COLOUR_MAPS[name]](np.linspace(0.0, 1.0, TABLE_SIZE))
    return np.round(rgba[:, :3] * 255).astype(np.uint8)


def colour_bar_png(name: str, height: int = 12) -> bytes:
    """A horizontal colour bar of map ``name`` as PNG bytes, one column per table entry (low values on the left)."""
    row = colour_table(name)[None, :, :]
    buf = io.BytesIO()
    Image.fromarray(np.repeat(row, height, axis=0), "RGB").save(buf, format="PNG")
    return buf.getvalue()


def relative_error(mean: np.ndarray, ref: np.ndarray, eps: float = RELATIVE_EPS) -> np.ndarray:
    """Signed relative error ``(img - ref) / sqrt(ref^2 + eps)``: its square averaged is relMSE (SPEC §6)."""
    return (mean - ref) / np.sqrt(ref * ref + eps)


@dataclass
class BiasMap:
    """Per-pixel bias test: ``sign`` is +1/-1 where the bias is significant, 0 elsewhere."""

    z: np.ndarray         # (H, W, 3) (mean - ref) / sqrt(var + var_ref)
    sign: np.ndarray      # (H, W) int8
    alpha_pixel: float    # the per-test level after Šidák correction
    tests: int            # pixel-channels tested
    untested: int         # masked pixel-channels not tested (zero or non-finite variance)
    constant: int = 0     # pixel-channels marked because their samples did not vary yet miss the exact value


def bias_map(mean, var, ref, mask, var_ref=None, alpha: float = 0.01, spp: int | None = None) -> BiasMap:
    """Where the bias ``mean - ref`` is significant, Šidák-corrected over every tested pixel-channel.

    Each pixel-channel is a two-sided test of ``mean = ref`` on ``z = (mean - ref) / sqrt(var + var_ref)``
    (``var`` is the variance of the mean; ``var_ref`` that of a Monte Carlo ground truth, 0 for
    an exact image): Student's t with ``spp - 1`` degrees of freedom when ``spp`` is given (the
    variance comes from the same samples, as in `metrics.job.bias_test`), normal otherwise.
    With heavy-tailed samples at low spp the sample mean is skewed and the test's level is only
    approximate. The per-test level is ``1 - (1 - alpha)**(1/m)`` over the ``m`` tested
    pixel-channels (Šidák), so an unbiased image shows a significant pixel with probability
    at most ``alpha`` (1% by default).

    A pixel-channel is not tested (``untested``) when its variance is zero (all its samples were
    equal: at low spp as likely a run of zeros near a shadow edge as a deterministic error) or,
    given ``spp``, when `metrics.job.t_testable` finds too few effective samples for a t test
    (the rule of the bias metric). The error map still shows it.

    Against an exact reference (``var_ref`` None, ``spp`` given), in an image whose samples did not
    vary in any pixel of a channel (a black image: as the job's test, `metrics.bias.p_value`), the
    pixel-channels whose samples did not vary yet miss the exact value (`metrics.constant.constant_off`)
    are marked, and counted in ``constant``, when their bound is below ``alpha``. A black image of a
    sampler that never reaches the light is marked wherever the exact value is not 0.
    """
    var_total = var + (0.0 if var_ref is None else var_ref)
    diff = mean - ref
    tested = mask[..., None] & (var_total > 0) & np.isfinite(var_total) & np.isfinite(diff)
    if spp is not None:
        tested &= t_testable(mean, var, spp)  # the same pixels as the bias metric tests
    m = int(tested.sum())
    off = np.zeros_like(tested)
    if var_ref is None and spp is not None:
        still = constant_pixels(mean, var, mask, spp)[mask].all(axis=0)  # channels without any variance
        off = constant_off(mean, var, ref, mask, spp) & still
        if not constant_bound(mean, var, ref, off, mask, spp) < alpha:
            off[:] = False
    alpha_pixel = sidak_level(alpha, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(tested, diff / np.sqrt(np.where(tested, var_total, 1.0)), 0.0)
    tail = stats.t(df=spp - 1).sf if spp is not None and spp >= 2 else stats.norm.sf
    significant = ((2 * tail(np.abs(z)) < alpha_pixel) & tested) | off
    # a pixel is marked with the sign of its most significant channel
    channel = np.argmax(np.where(significant, np.abs(z), -1.0), axis=-1)[..., None]
    signed = np.take_along_axis(diff, channel, axis=-1)[..., 0]
    sign = np.where(significant.any(axis=-1), np.sign(signed), 0).astype(np.int8)
    untested = int((mask[..., None] & ~tested & ~off).sum())
    return BiasMap(z=z, sign=sign, alpha_pixel=alpha_pixel, tests=m, untested=untested, constant=int(off.sum()))


def encode_array(a: np.ndarray, dtype=np.float32) -> str:
    """Little-endian raw bytes of ``a`` as base64 (the page decodes it into a typed array).

    ``float16`` halves the page's size (3 significant digits, enough to colour and to read a
    pixel); the tables and tests use the float32/float64 values.
    """
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode("ascii")


def half_scale(a: np.ndarray) -> float:
    """A power of two that brings the largest finite ``|a|`` to at most 1, so ``a / scale`` fits float16."""
    finite = np.abs(a[np.isfinite(a)])
    top = float(finite.max()) if finite.size else 0.0
    return float(2.0 ** np.ceil(np.log2(top))) if top > 0 else 1.0


@dataclass
class JobImages:
    """A job's render and its reference, as (H, W, 3) float64 arrays and an (H, W) mask."""

    mean: np.ndarray
    var: np.ndarray
    mask: np.ndarray
    ref: np.ndarray | None = None
    var_ref: np.ndarray | None = None  # a Monte Carlo ground truth's variance; None for an exact image
    flip: np.ndarray | None = None  # the stored HDR-FLIP map against `ref` (bssrdf_api.exr), if the image has one
    batches: np.ndarray | None = None  # (H, W, B, 3) batch means, when asked for and stored


def load_job_images(store_dir, image_path, exact_path=None, batches: bool = False) -> JobImages:
    """Read a job's EXR (channels R, G, B, var.R, var.G, var.B, mask) and its exact/ground-truth EXR.

    Paths are relative to ``store_dir``. The mask is the render's mask and, with a
    reference, the reference's mask too. With ``batches``, also the batch means
    (`bssrdf_api.exr.split_batches`; None when the EXR has none).
    """
    channels = read_exr(Path(store_dir) / image_path)[0]
    mean, var, mask = split_channels(channels)
    mask = np.ones(mean.shape[:2], bool) if mask is None else mask
    ref = var_ref = None
    if exact_path:
        path = (Path(store_dir) / exact_path).resolve()
        stat = path.stat() if path.is_file() else None
        ref, var_ref, ref_mask = _reference(path, stat and (stat.st_ino, stat.st_mtime_ns, stat.st_ctime_ns, stat.st_size))
        if ref_mask is not None:
            mask = mask & ref_mask
    return JobImages(mean=mean, var=var, mask=mask, ref=ref, var_ref=var_ref,
                     flip=split_flip(channels) if ref is not None else None,
                     batches=split_batches(channels) if batches else None)


@functools.lru_cache(maxsize=64)
def _reference(path: Path, stamp) -> tuple:
    """A reference EXR's mean, variance and mask, read-only: read once for the many jobs that share it
    (the exact images and ground truths; ``stamp``, its inode, times and size, keys a file rewritten since)."""
    channels = split_channels(read_exr(path)[0])
    for a in channels:
        if a is not None:
            a.flags.writeable = False
    return channels


def row_images(store_dir, row, batches: bool = False) -> JobImages:
    """The images of a result row of the store (its ``image_path`` and ``exact_path``, when set);
    ``batches`` as in `load_job_images`."""
    def path(key):
        v = row.get(key)
        return v if isinstance(v, str) and v else None

    return load_job_images(store_dir, path("image_path"), path("exact_path"), batches)
