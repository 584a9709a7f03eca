"""A job's bias verdict in words, from its stored metrics: what it is, and what would make it testable.

Every job compared with a reference ends in one of: *broken* (NaN or Inf pixels where the reference
is finite: a failure, `metrics.job.broken_pixels`), *biased* (the run-level verdict
``bias_detected``), *no bias detected* (with ``bias_mdb_run``, the relative bias that verdict would
have seen with 80% power), or *not testable* for one of `REASONS`. A not-testable job says what
would make it testable: the spp at which its skewness (which falls as 1/sqrt(spp)) would be below
`SKEWNESS_MAX`, or its effective samples (which grow as spp) would reach `MIN_EFFECTIVE_SAMPLES`,
or the change of strategy or reference it needs. A render that is 0 where the exact image is 0 in
every pixel (no light within Rm) is *no light*: no sampler can be judged there. An image of zero variance against a ground truth
is no reason: the reference's variance carries its test (metrics/bias.py). docs/statistics.md.

The point cloud (strategy `POINT_CLOUD`) is deterministic given its point set (var = 0) and *biased
by construction*: its verdict says so with its error against the reference (``relative_error``,
less the reference's own noise ``reference_noise`` in quadrature), spacing and ε
(docs/point-clouds.md), never a noise-based test.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import PurePosixPath

from metrics.bias import MIN_EFFECTIVE_SAMPLES, SKEWNESS_MAX
from metrics.job import broken_text

SKEWED = "skewed"
INFINITE = "variance not finite"
FEW_SAMPLES = "too few effective samples"
NO_VARIANCE = "no variance"
NO_REFERENCE = "no reference"
NO_LIGHT = "no light"
POINT_CLOUD = "point-cloud"  # the strategy name reference.strategy.POINT_CLOUD (metrics read names as data)
REASONS = (SKEWED, INFINITE, FEW_SAMPLES, NO_LIGHT, NO_VARIANCE, NO_REFERENCE)


@dataclass(frozen=True)
class Verdict:
    """``kind``: broken, biased, unbiased (no bias detected), not testable or failed; ``text`` what the
    report's cell says; ``reason`` one of `REASONS` when not testable; ``remedy`` what would make it testable."""

    kind: str
    text: str
    reason: str | None = None
    remedy: str | None = None


def _get(row, name) -> float:
    try:
        return float(row.get(name))
    except (TypeError, ValueError):
        return math.nan


def _spp_for(spp: float, factor: float) -> str:
    need = spp * factor
    return f"about {int(math.ceil(need)):,} spp" if spp > 0 and math.isfinite(need) else "more samples"


def _params(row) -> dict:
    """The job's implementation parameters: the store's JSON text or a parsed dict."""
    p = row.get("params")
    if isinstance(p, str):
        try:
            p = json.loads(p)
        except ValueError:
            return {}
    return p if isinstance(p, dict) else {}


REFERENCE_NAMES = {"exact": "the exact value", "converged": "the converged render", "ground-truth": "the ground truth"}


def _reference_name(row) -> str:
    """What the job was compared with, from its reference's cache folder (``cache/<kind>/...``)."""
    parts = PurePosixPath(str(row.get("exact_path") or "")).parts
    return REFERENCE_NAMES.get(parts[1] if len(parts) > 2 else "", "its reference")


def point_cloud_verdict(row) -> Verdict:
    """A point-cloud job against its reference: biased by construction, by how much, at which spacing and ε.

    Against a noisy reference (a converged render) the error the point cloud adds is
    ``sqrt(relative_error² - reference_noise²)``: the two are independent and add in quadrature."""
    p = _params(row)
    setting = f"spacing {float(p.get('spacing', math.nan)):g} mm, ε {float(p.get('epsilon', 0.0)):g}"
    error, noise, against = _get(row, "relative_error"), _get(row, "reference_noise"), _reference_name(row)
    if not math.isfinite(error):
        return Verdict("biased", f"biased by construction ({setting})")
    if not noise > 0:
        return Verdict("biased", f"biased by construction: error {error:.2%} against {against} ({setting})")
    if error <= noise:
        return Verdict("biased", f"biased by construction: error within the noise ({noise:.2%}) of {against} "
                                 f"({setting})")
    return Verdict("biased", f"biased by construction: error {math.sqrt(error**2 - noise**2):.2%} against {against} "
                             f"(its noise of {noise:.2%} taken out; {setting})")


def job_verdict(row) -> Verdict:
    """The verdict of a result row (a dict or pandas Series of the store's columns and metrics)."""
    if row.get("status", "ok") != "ok":
        return Verdict("failed", "failed")
    broken = broken_text(row)
    if broken:
        return Verdict("broken", broken)
    reference = row.get("exact_path")
    compared = isinstance(reference, str) and bool(reference)
    if row.get("strategy") == POINT_CLOUD and compared:
        return point_cloud_verdict(row)
    detected, spp = _get(row, "bias_detected"), _get(row, "spp")
    if detected == 1:
        constant = _get(row, "bias_constant")
        held = _get(row, "bias_effective") < MIN_EFFECTIVE_SAMPLES or not math.isfinite(_get(row, "bias_mdb"))
        return Verdict("biased", f"biased ({int(constant)} px·ch constant, off the exact value)"
                       if constant > 0 and held else "biased")
    if _get(row, "variance_finite") == 0:
        return Verdict("not testable", f"not testable: {INFINITE}", INFINITE,
                       "a strategy of bounded weights (axis MIS): more samples do not help")
    skew, effective = _get(row, "bias_skewness"), _get(row, "bias_effective")
    if math.isnan(_get(row, "bias_p_sidak")) and skew > SKEWNESS_MAX:
        return Verdict("not testable", f"not testable: {SKEWED} (g = {skew:.2g})", SKEWED,
                       f"{_spp_for(spp, (skew / SKEWNESS_MAX) ** 2)} (g falls as 1/√spp below {SKEWNESS_MAX})")
    if effective == 0 and _get(row, "bias") == 0 and _get(row, "bias_constant") == 0:
        return Verdict("not testable", f"not testable: {NO_LIGHT} (the exact image and the render are 0)", NO_LIGHT,
                       "a wider profile or a thinner object: no light reaches these pixels within Rm")
    if effective < MIN_EFFECTIVE_SAMPLES:
        factor = MIN_EFFECTIVE_SAMPLES / effective if effective > 0 else math.inf
        return Verdict("not testable", f"not testable: {FEW_SAMPLES} ({effective:.2g})", FEW_SAMPLES,
                       f"{_spp_for(spp, factor)} ({MIN_EFFECTIVE_SAMPLES} effective samples; they grow as spp)")
    if detected == 0:
        return Verdict("unbiased", "no bias detected")
    if math.isnan(_get(row, "bias")) and not compared:
        return Verdict("not testable", f"not testable: {NO_REFERENCE}", NO_REFERENCE,
                       "compare it with the exact value or a ground truth (a suite's compare)")
    return Verdict("not testable", f"not testable: {NO_VARIANCE}", NO_VARIANCE,
                   "at least 2 spp, or batch means (bssrdf_api.batches), or var.R var.G var.B channels")
