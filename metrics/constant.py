"""Pixels whose samples do not vary yet miss the exact value: a bias no variance can test (SPEC §6).

A pixel-channel whose ``spp >= 2`` samples were all equal (variance of the mean at most
``(CONSTANT_SAMPLES mean)^2``) has no sampling error the t, F or chi-square tests can see; when its
mean differs from the exact value by more than rounding (`AGREEMENT` relative, `AGREEMENT_FLOOR` of
the image's level), the difference is deterministic. An image of such pixels only (a sampler whose
probes never reach the light) has zero variance and no effective samples, so the variance tests hold
it back as "not testable"; this bound judges such an image instead (`metrics.bias.p_value`: only
an image the variance test holds back; in a testable one the pixels are part of the error it sees).

**The bound.** It judges an image whose samples did not vary in any pixel of a channel (a
channel without any variance), where the variance test has nothing to work with. Under the null
each pixel's samples ``X`` have the exact mean ``r_i`` and some variance ``s_i^2``. A pixel whose
``spp`` samples all equal ``c_i != r_i`` had every sample on one side of ``r_i`` at distance
``e_i = |r_i - c_i|``; by Cantelli's inequality a sample lies beyond ``c_i`` with probability
``q_i >= e_i^2 / (e_i^2 + s_i^2)``, so the chance of the set ``C`` of such pixels is at most
``exp(-spp sum_C q_i)`` (pixels are independent). ``C`` is every pixel of the channel that is not
exact by construction (a pixel whose samples are the exact value every time has no chance to vary):
a set the data do not choose. By Cauchy-Schwarz ``sum_C q_i >= (sum_C e_i)^2 / sum_C (e_i^2 +
s_i^2)``, and ``sum_C s_i^2 <= spp (sum_all r_i)^2 / E`` for an estimator of ``E`` effective
samples (``mean^2 / variance of the mean``, as `metrics.bias`). So

    p <= exp(-S),  S = spp (sum_C e_i)^2 / (sum_C e_i^2 + spp (sum_all r_i)^2 / E),

the largest ``S`` over the channels without variance, with ``E = BLIND_EFFECTIVE`` (100): the bound
holds for estimators of at least 100 effective samples. A black image of a sampler that should see
the light gets ``S ~ 100``, ``p ~ 4e-44``: flagged in any run. An image with any varying pixel in
every channel is left to the variance test (with a few hits, its constant pixels are chosen by the
data: a pixel-set bound would flag a correct sampler of 5-10 expected hits in most seeds). The bound
cannot tell a biased sampler from an unbiased one that expects fewer than ~100 informative samples
in the whole image and found none: the 1 mm cube under a 353 mm Gaussian at 256 spp expects 0.2
hits, renders black and reads biased (docs/statistics.md). Measured false-positive rate and power:
docs/statistics.md, tests/test_constant_pixels.py.
"""

from __future__ import annotations

import math

import numpy as np

CONSTANT_SAMPLES = 1e-12  # a variance of the mean below (1e-12 mean)^2 is rounding: the samples were all equal
AGREEMENT = 1e-5          # relative: the exact image's accuracy (1e-6, docs/exact.md) and float32 rounding, with room
AGREEMENT_FLOOR = 1e-9    # absolute, as a share of the image's mean exact level: a tail far below the image
BLIND_EFFECTIVE = 100.0   # the bound holds for estimators with at least this many effective samples


def constant_pixels(mean, var, mask, spp: int) -> np.ndarray:
    """(H, W, 3) bool: masked pixel-channels whose ``spp >= 2`` samples were all equal."""
    mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
    seen = np.asarray(mask, dtype=bool)[..., None] & np.isfinite(mean) & np.isfinite(var)
    return seen & (spp >= 2) & (var <= (CONSTANT_SAMPLES * mean) ** 2)


def constant_off(mean, var, ref, mask, spp: int) -> np.ndarray:
    """(H, W, 3) bool: the constant pixel-channels (`constant_pixels`) whose mean misses the exact
    value ``ref`` by more than ``AGREEMENT max(|mean|, |ref|) + AGREEMENT_FLOOR level`` (``level``: the
    channel's mean ``|ref|`` over the mask)."""
    mean, ref = np.asarray(mean, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    level = np.abs(ref[mask]).mean(axis=0) if mask.any() else np.zeros(3)
    tolerance = AGREEMENT * np.maximum(np.abs(mean), np.abs(ref)) + AGREEMENT_FLOOR * level
    with np.errstate(invalid="ignore"):
        return constant_pixels(mean, var, mask, spp) & np.isfinite(ref) & (np.abs(mean - ref) > tolerance)


def constant_bound(mean, var, ref, off, mask, spp: int, effective: float = BLIND_EFFECTIVE) -> float:
    """The p-value bound ``exp(-max_c S_c)`` of the module docstring for the pixel-channels `off`
    (`constant_off`) of the channels whose every masked pixel is constant (`constant_pixels`, from
    ``var``, the variance of each pixel's mean); 1.0 when there are none."""
    mask = np.asarray(mask, dtype=bool)
    off = np.asarray(off, dtype=bool)
    if not off[mask].any():
        return 1.0
    mean, ref = np.asarray(mean, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    e = np.where(off, np.abs(mean - ref), 0.0)[mask]        # (n, 3)
    total = np.abs(ref[mask]).sum(axis=0)                     # sum_all r_i (exact values are >= 0)
    still = constant_pixels(mean, var, mask, spp)[mask].all(axis=0)  # channels without any variance
    mass, square = e.sum(axis=0), (e * e).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(still & (mass > 0), spp * mass**2 / (square + spp * total**2 / effective), 0.0)
    return math.exp(-float(np.max(s)))
