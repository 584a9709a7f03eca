"""The talk's Figure 1 from the harness's own images: four panels, their relative-variance maps, two ratios.

King, Kulla, Conty, Fajardo, "BSSRDF Importance Sampling" (SIGGRAPH 2013 talk), Figure 1: a simple
BSSRDF without (a) and with (b) axis MIS at 25 spp; a complex BSSRDF (skin) without (c) and with (d)
weight MIS at 16 spp (SPEC §3 names the strategies after these panels). Each pair is rendered with the
same seed, so the panels differ by their strategy alone. Under each pair the ratio its claim is tested
with (`reports.claims`): the p99 of the relative variance var × spp / mean² for axis MIS (its tail),
the mean variance for weight MIS, each with its 95% interval over the pixel-channels.

`figure_png` draws the panels (`panel_images`: a job's images by panel letter) with matplotlib;
``bssrdf-bench figure1`` renders them, the report's first section reads them from a run's jobs.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from metrics.uniformity import lit_channels, relative_variance
from reports.claims import bootstrap_ratio, mean_ratio, p99, paired_relvar, paired_var
from reports.plots import STYLE


@dataclass(frozen=True)
class Panel:
    """One panel of Figure 1: its letter, caption, and the job that renders it."""

    letter: str
    caption: str
    profile: str
    strategy: str
    spp: int


# The simple BSSRDF: one Gaussian whose Rm = √(12.46 v) = 1.1 mm is as large as the sphere (R = 1 mm), so
# probes along the normal graze the surface over much of the image (at v = 0.01 the sphere is nearly flat
# within Rm, and 25 spp do not show the difference: relvar is at most spp).
SIMPLE = "gaussian:v=0.1"
PANELS = (
    Panel("a", "one Gaussian, no axis MIS", SIMPLE, "normal/mis/all", 25),
    Panel("b", "one Gaussian, axis MIS", SIMPLE, "mis-uniform/mis/all", 25),
    Panel("c", "skin, no weight MIS", "skin", "mis-uniform/single/all", 16),
    Panel("d", "skin, weight MIS", "skin", "mis-uniform/mis/all", 16),
)
SCENE = "sphere"         # curved: axis normal's denominator |n·N| reaches 0 at the silhouette
RESOLUTION = (256, 256)  # where a panel's noise is visible


@dataclass(frozen=True)
class Ratio:
    """The measured ratio under a pair: ``value`` of the ``without`` panel over the ``with`` panel."""

    pair: str        # "a/b"
    quantity: str    # what is compared
    value: float
    low: float
    high: float

    def text(self) -> str:
        return f"({self.pair}) {self.quantity}: ×{self.value:.3g} [{self.low:.3g}, {self.high:.3g}]"

    def as_json(self) -> dict:
        return {"pair": self.pair, "quantity": self.quantity, "ratio": self.value, "low": self.low,
                "high": self.high}


def ratios(images: dict, spp: dict) -> list[Ratio]:
    """The two ratios of Figure 1 from the panels' images (``images[letter]`` with ``mean``, ``var``,
    ``mask``; ``spp[letter]``): (a)/(b) the p99 of the relative variance (percentile bootstrap), (c)/(d)
    the mean variance (ratio estimator's normal interval), both over the pixel-channels lit in both."""
    ra, rb = paired_relvar(images["a"], spp["a"], images["b"], spp["b"])
    axis = Ratio("a/b", "p99 of relative variance", *bootstrap_ratio(ra, rb, p99))
    weight = Ratio("c/d", "mean variance", *mean_ratio(*paired_var(images["c"], images["d"])))
    return [axis, weight]


def tone_map(mean: np.ndarray, mask: np.ndarray, white: float) -> np.ndarray:
    """An (H, W, 3) sRGB image in [0, 1]: ``mean / white`` clipped, the sRGB curve (IEC 61966-2-1); the
    background grey."""
    x = np.clip(np.nan_to_num(np.asarray(mean, dtype=np.float64) / white), 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.where(np.asarray(mask, bool)[..., None], srgb, 0.25)


def relvar_map(img, spp: int) -> np.ndarray:
    """Per pixel, the mean over the lit channels of var × spp / mean²; NaN where no channel is lit."""
    r = relative_variance(img.mean, img.var, spp)
    lit = lit_channels(img.mean, img.mask)
    with np.errstate(invalid="ignore"):
        return np.where(lit.any(axis=2), np.where(lit, r, 0.0).sum(axis=2) / lit.sum(axis=2), np.nan)


def white_point(images: dict) -> float:
    """One exposure for all panels: the 99th percentile of the seen pixels' channels of panel (b) or
    (d), whose variance is the lowest (so a firefly does not set it)."""
    values = [np.asarray(images[k].mean)[np.asarray(images[k].mask, bool)] for k in ("b", "d") if k in images]
    seen = np.concatenate([v.ravel() for v in values]) if values else np.zeros(0)
    seen = seen[np.isfinite(seen) & (seen > 0)]
    return float(np.percentile(seen, 99)) if seen.size else 1.0


def figure_png(images: dict, spp: dict, measured: list[Ratio], title: str) -> bytes:
    """Figure 1 as PNG bytes: the four panels in a row, their relative-variance maps beneath on one
    log colour scale, the ratio under each pair.

    Parameters
    ----------
    images : dict
        Panel letter -> images with ``mean``, ``var`` (H, W, 3) and ``mask`` (H, W).
    spp : dict
        Panel letter -> samples per pixel.
    measured : list of Ratio
        `ratios` of the panels.
    title : str
        The line above the panels (scene, resolution, seed).
    """
    white = white_point(images)
    maps = {p.letter: relvar_map(images[p.letter], spp[p.letter]) for p in PANELS}
    finite = np.concatenate([m[np.isfinite(m) & (m > 0)] for m in maps.values()])
    lo, hi = (np.percentile(finite, [1, 99.9]) if finite.size else (1e-3, 1.0))
    norm = LogNorm(vmin=max(lo, 1e-12), vmax=max(hi, lo * 10, 1e-11))
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(10.4, 5.9), dpi=100)
        fig.suptitle(title, fontsize=9, y=0.985)
        grid = fig.add_gridspec(2, 4, left=0.01, right=0.9, top=0.88, bottom=0.08, wspace=0.04, hspace=0.16)
        for col, p in enumerate(PANELS):
            top, bottom = fig.add_subplot(grid[0, col]), fig.add_subplot(grid[1, col])
            top.imshow(tone_map(images[p.letter].mean, images[p.letter].mask, white), interpolation="nearest")
            top.set_title(f"({p.letter}) {p.caption}\n{p.strategy}, {spp[p.letter]} spp", fontsize=8)
            shown = bottom.imshow(np.ma.masked_invalid(maps[p.letter]), cmap="viridis", norm=norm,
                                  interpolation="nearest")
            bottom.set_facecolor("0.25")
            for ax in (top, bottom):
                ax.set_xticks([])
                ax.set_yticks([])
                ax.grid(False)
        for r, x in zip(measured, (0.01 + 0.89 / 4, 0.01 + 3 * 0.89 / 4)):
            ok = all(math.isfinite(v) for v in (r.value, r.low, r.high))
            fig.text(x, 0.03, r.text() if ok else f"({r.pair}) {r.quantity}: not measurable", ha="center",
                     va="center", fontsize=9, fontweight="bold")
        bar = fig.colorbar(shown, cax=fig.add_axes((0.915, 0.08, 0.015, 0.37)))
        bar.set_label("relative variance var × spp / mean²")
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()
