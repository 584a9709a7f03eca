"""Passes of samples until a sample count or a target precision, with per-pixel sums.

A pass traces ``k`` samples of every ray as one wavefront, seeded by
`pass_seed` (seed, samples done before it), so a render is reproducible from
its seed and its pass sizes. With a sample count the passes are as large as
`LANES` allows. With a target relative standard error ``REL`` the first pass
has `FIRST_SPP` samples; after each pass the median over the seen pixels of
``stderr / mean`` (per channel, the largest) predicts the samples still
needed, ``n (rel / REL)^2`` (the standard error falls as 1/sqrt(n)), and the
next pass takes them, at most `GROWTH` times the samples done so far, so an
early, noisy estimate cannot overshoot far. The sizes follow from the samples
alone, so a target render is as reproducible (and as cacheable) as a count.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from bssrdf_api.errors import InputError

LANES = 1 << 20  # samples per JIT pass (the pass split seeds the samples: changing it needs a new FORMAT)
FIRST_SPP = 16   # first pass of a target-precision render
GROWTH = 4.0     # a target pass takes at most this many times the samples done so far
MARGIN = 1.05    # aim 5% past the predicted samples, so the target is usually reached in one more pass


@dataclass(frozen=True)
class Schedule:
    """When a render stops: `spp` samples, or `target_stderr` (capped by `spp`, stopped by `max_seconds`)."""

    spp: int | None
    target_stderr: float | None = None
    max_seconds: float | None = None

    @classmethod
    def make(cls, spp, target_stderr=None, max_seconds=None) -> "Schedule":
        """Validated schedule (raises `InputError` naming the option)."""
        if target_stderr is None:
            if isinstance(spp, bool) or not isinstance(spp, int) or spp < 2:
                raise InputError("--spp", f"must be an integer >= 2 (the variance needs two samples), got {spp!r}")
            if max_seconds is not None:
                raise InputError("--max-seconds", "applies only with --target-stderr")
            return cls(spp)
        if not (isinstance(target_stderr, (int, float)) and 0 < target_stderr < 1):
            raise InputError("--target-stderr", f"must be a relative error in (0, 1), got {target_stderr!r}")
        if spp is not None and (isinstance(spp, bool) or not isinstance(spp, int) or spp < FIRST_SPP):
            raise InputError("--spp", f"with --target-stderr caps the samples: an integer >= {FIRST_SPP}, got {spp!r}")
        if max_seconds is not None and not (isinstance(max_seconds, (int, float)) and max_seconds > 0):
            raise InputError("--max-seconds", f"must be > 0, got {max_seconds!r}")
        return cls(spp, float(target_stderr), None if max_seconds is None else float(max_seconds))

    def fields(self) -> dict:
        """What decides the samples (for the cache key and the EXR); `max_seconds` only cuts a render short."""
        if self.target_stderr is None:
            return {"spp": self.spp}
        return {"target_stderr": self.target_stderr, "max_spp": self.spp}


@dataclass
class Sums:
    """Per-ray sums of the samples and of their squares."""

    s1: np.ndarray
    s2: np.ndarray
    n: int = 0
    bad: int = 0
    reached: bool = True
    relative_stderr: float = math.nan
    seconds: float = field(default=0.0)

    def add(self, values: np.ndarray) -> None:
        """Add samples of shape (k, rays, 3); non-finite ones count as 0 (and are counted)."""
        finite = np.isfinite(values)
        self.bad += int(np.count_nonzero(~finite.all(axis=-1)))
        values = np.where(finite, values, 0.0)
        self.s1 += values.sum(axis=0)
        self.s2 += (values * values).sum(axis=0)
        self.n += values.shape[0]

    def mean_and_variance(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-ray mean and variance of the mean, s^2 / n."""
        mean = self.s1 / self.n
        return mean, np.maximum(self.s2 - self.n * mean * mean, 0.0) / (self.n * (self.n - 1.0))

    def median_relative_stderr(self, seen: np.ndarray) -> float:
        """Median over the seen rays of the largest channel's stderr / |mean| (inf where the mean is 0)."""
        if self.n < 2 or not seen.any():
            return math.inf
        mean, var = self.mean_and_variance()
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(mean[seen] != 0, np.sqrt(var[seen]) / np.abs(mean[seen]), np.inf)
        return float(np.median(rel.max(axis=-1)))


def pass_seed(seed: int, index: int) -> int:
    """A 32-bit sampler seed for pass `index` (SeedSequence: independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0])


def next_pass(sums: Sums, schedule: Schedule, largest: int) -> int:
    """Samples of the next pass (0: stop)."""
    cap = schedule.spp if schedule.spp is not None else math.inf
    if schedule.target_stderr is None:
        return int(min(largest, cap - sums.n))
    if sums.n == 0:
        return int(min(FIRST_SPP, largest, cap))
    if sums.relative_stderr <= schedule.target_stderr:
        return 0
    needed = math.ceil(MARGIN * sums.n * (sums.relative_stderr / schedule.target_stderr) ** 2) \
        if math.isfinite(sums.relative_stderr) else sums.n * GROWTH
    return int(max(1, min(needed - sums.n, GROWTH * sums.n, largest, cap - sums.n)))


def run_passes(sample, rays: int, schedule: Schedule, seed: int, one_at_a_time: bool, progress=False,
               label="volpath", seen=None) -> Sums:
    """Trace passes until `schedule` says stop.

    Parameters
    ----------
    sample : callable (k, pass seed) -> (k, rays, 3) array
    rays : int
    schedule : Schedule
    seed : int
    one_at_a_time : bool
        Scalar variants: one sample per pass.
    progress : bool
        A tqdm bar (on a terminal) with the current median relative stderr and the time left.
    Stops, with a target, at the target, at ``schedule.spp``, or after the pass that runs past
    ``schedule.max_seconds`` (but not before `FIRST_SPP` samples).
    seen : (rays,) bool array, optional
        The rays whose error the target counts (default all).
    """
    seen = np.ones(rays, dtype=bool) if seen is None else np.asarray(seen, dtype=bool)
    sums = Sums(np.zeros((rays, 3)), np.zeros((rays, 3)))
    largest = 1 if one_at_a_time else max(1, LANES // rays)
    start = time.perf_counter()
    show = progress and sys.stderr.isatty()
    with tqdm(total=schedule.spp, unit="spp", desc=label, disable=not show) as bar:
        while (k := next_pass(sums, schedule, largest)) > 0:
            sums.add(np.asarray(sample(k, pass_seed(seed, sums.n)), dtype=np.float64))
            sums.relative_stderr = sums.median_relative_stderr(seen)
            elapsed = time.perf_counter() - start
            bar.update(k)
            bar.set_postfix_str(_status(sums, schedule, elapsed), refresh=True)
            if schedule.max_seconds is not None and elapsed > schedule.max_seconds and sums.n >= FIRST_SPP:
                break  # never before the first pass's samples (a scalar variant takes them one at a time)
    if schedule.target_stderr is not None:
        sums.reached = sums.relative_stderr <= schedule.target_stderr
    sums.seconds = time.perf_counter() - start
    return sums


def _status(sums: Sums, schedule: Schedule, elapsed: float) -> str:
    """'rel err 0.031 -> 0.02, ~12 s left' (the time left from the samples still predicted)."""
    rel = sums.relative_stderr
    if schedule.target_stderr is None:
        left = elapsed / sums.n * (schedule.spp - sums.n)
        return f"rel err {rel:.3g}, ~{left:.0f} s left"
    wanted = sums.n * (rel / schedule.target_stderr) ** 2 if math.isfinite(rel) else math.inf
    if schedule.spp is not None:
        wanted = min(wanted, schedule.spp)
    left = elapsed / sums.n * max(wanted - sums.n, 0.0)
    return f"rel err {rel:.3g} -> {schedule.target_stderr:g}, ~{left:.0f} s left"
