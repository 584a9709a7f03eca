"""NVIDIA FLIP (Andersson et al. 2020, 2021) of an image against its reference: package ``flip-evaluator``.

Settings (SPEC §6; docs/plugins.md):

- HDR-FLIP on the linear images (``flip_evaluator.evaluate(ref, test, "HDR")``): linear
  RGB read as linear sRGB, tone mapper ACES, the exposure range ``startExposure`` to
  ``stopExposure`` and the number of exposures computed by FLIP from the reference
  (so every job compared with one reference is seen at the same exposures);
- 67 pixels per degree (FLIP's default: a 0.7 m wide 3840-pixel display seen from 0.7 m);
- pixels the camera does not see are 0 in both images; negative and non-finite values
  are set to 0 (HDR-FLIP takes non-negative radiance);
- the value is the mean of the FLIP map over the masked pixels (0 = identical, 1 = the
  largest perceived difference).
"""

from __future__ import annotations

import math

import flip_evaluator
import numpy as np

FLIP_PPD = 67.0  # FLIP's default viewing condition, stated here so a change of default cannot pass unseen


def _linear(img: np.ndarray, mask: np.ndarray) -> np.ndarray:
    img = np.nan_to_num(np.asarray(img, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.ascontiguousarray(np.where(mask[..., None], np.maximum(img, 0.0), 0.0), dtype=np.float32)


def flip_map(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    """The HDR-FLIP error map (H, W) of `mean` against `ref`, both linear (H, W, 3); None when the
    reference is black over the mask (FLIP's exposure range is undefined)."""
    mask = np.asarray(mask, dtype=bool)
    reference = _linear(ref, mask)
    if not mask.any() or not reference.max() > 0:
        return None
    error, _, _ = flip_evaluator.evaluate(reference, _linear(mean, mask), "HDR", applyMagma=False,
                                          computeMeanError=False, parameters={"ppd": FLIP_PPD})
    return np.asarray(error, dtype=np.float64).reshape(mask.shape)


def flip(mean: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """Mean HDR-FLIP over the masked pixels (NaN without masked pixels or with a black reference)."""
    return map_mean(flip_map(mean, ref, mask), mask)


def map_mean(error: np.ndarray | None, mask: np.ndarray) -> float:
    """The metric of a `flip_map`: its mean over the masked pixels (NaN for None)."""
    return math.nan if error is None else float(error[np.asarray(mask, dtype=bool)].mean())
