"""What every implementation hands back: a point estimate or a rendered image."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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

    def channels(self) -> dict[str, np.ndarray]:
        """The EXR channels of SPEC/issue 3: R, G, B, var.R, var.G, var.B, mask."""
        out = {}
        for c, name in enumerate("RGB"):
            out[name] = self.mean[..., c].astype(np.float32)
            out[f"var.{name}"] = self.var[..., c].astype(np.float32)
        out["mask"] = self.mask.astype(np.float32)
        return out
