"""What every implementation hands back: a point estimate or a rendered image.

A `RenderResult` may carry, besides its mean and variance, what the bias and
variance verdicts need (API 1.1; docs/statistics.md): the covariance of the
mean between channels, the third central moment (API 1.2), per-pixel batch means
(`bssrdf_api.batches`), the image's largest samples and the largest ratio of a
sample to its pixel's mean (`bssrdf_api.tail`) and, for axis MIS, the smallest
axis denominator reached. All default to None: plug-ins that do not provide them still work, and
the metrics say what is missing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

COV_CHANNELS = ("cov.RG", "cov.RB", "cov.GB")
M3_CHANNELS = ("m3.R", "m3.G", "m3.B")


@dataclass
class PointEstimate:
    """The mean over `samples` per-sample sums at one shading point, per channel."""

    value: np.ndarray   # (3,)
    stderr: np.ndarray  # (3,) standard error of `value`
    samples: int
    seconds: float
    probe_rays: int
    warnings: tuple[str, ...] = ()

    def as_json(self) -> dict:
        return {"value": self.value.tolist(), "stderr": self.stderr.tolist(), "samples": self.samples,
                "seconds": self.seconds, "probe_rays": self.probe_rays, "warnings": list(self.warnings)}


@dataclass
class RenderResult:
    """Per-pixel mean and variance of the mean, and where the camera sees the object."""

    mean: np.ndarray  # (H, W, 3)
    var: np.ndarray   # (H, W, 3) variance of the mean (sample variance / spp)
    mask: np.ndarray  # (H, W) bool
    spp: int
    seconds: float
    probe_rays: int
    warnings: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    cov: np.ndarray | None = None      # (H, W, 3) covariance of the mean between channels RG, RB, GB
    m3: np.ndarray | None = None       # (H, W, 3) sum of cubed deviations from the pixel mean / spp^3 (API 1.2)
    batches: np.ndarray | None = None  # (H, W, BATCHES, 3) per-batch means of each pixel's samples
    tail: np.ndarray | None = None     # (k,) the image's largest samples (channel sums), descending
    max_sample_ratio: float | None = None  # the largest sample / its pixel's mean
    min_denominator: float | None = None  # smallest sum_a pi_a |a . n(x)| over the hits (SPEC §3)

    def channels(self) -> dict[str, np.ndarray]:
        """The EXR channels (bssrdf_api.exr): R, G, B, var.R, var.G, var.B, mask, and the optional
        cov.RG, cov.RB, cov.GB, m3.R, m3.G, m3.B and batch.<b>.R/G/B."""
        out = {}
        for c, name in enumerate("RGB"):
            out[name] = self.mean[..., c].astype(np.float32)
            out[f"var.{name}"] = self.var[..., c].astype(np.float32)
        out["mask"] = self.mask.astype(np.float32)
        if self.cov is not None:
            for c, name in enumerate(COV_CHANNELS):
                out[name] = self.cov[..., c].astype(np.float32)
        if self.m3 is not None:
            for c, name in enumerate(M3_CHANNELS):
                out[name] = self.m3[..., c].astype(np.float32)
        if self.batches is not None:
            for b in range(self.batches.shape[2]):
                for c, name in enumerate("RGB"):
                    out[f"batch.{b}.{name}"] = self.batches[:, :, b, c].astype(np.float32)
        return out

    def metadata(self) -> dict:
        """What goes in the EXR header beside the channels: the tail, the largest ratio, the smallest
        denominator."""
        out = {}
        if self.tail is not None:
            out["tail"] = [float(x) for x in self.tail]
        if self.max_sample_ratio is not None:
            out["max_sample_ratio"] = float(self.max_sample_ratio)
        if self.min_denominator is not None:
            out["min_denominator"] = float(self.min_denominator)
        return out
