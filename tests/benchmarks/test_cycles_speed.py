"""Real Cycles beside the fast path on the Cycles suite's scenes (issue 28 item 5; docs/cycles.md "Speed").

Per scene of `suites/cycles.toml`, on its first (grey) profile, 16 x 16 pixels, one thread, all in one run:

- the marginal CPU time per sample of real Cycles (`impl_cycles`: its renders' CPU time, without
  Blender's start-up and scene build), of the fast path's ``mis-uniform/mis/all`` and of our model
  ``cycles-5.0`` (their tile jobs' CPU time): the difference between `HIGH` and `LOW` spp over the
  difference in samples, each time the least of a few interleaved rounds;
- TTUV, time to unit variance: that time per sample x the per-sample variance of the pixel values
  (the variance of the mean x spp, averaged over the seen pixels and channels, at `HIGH` spp);
- the two targets as ratios: ``fast_over_cycles`` (at most 1) and ``model_over_fast`` (at most 1.25);
- the per-stage thread CPU time of both strategies (`tools.stage_costs`, grouped by what the stage
  does), and, where a target is missed, the stage that costs the difference (``missed``).

The figures go to ``extra_info``; no test asserts a time. Under ``--benchmark-disable`` (`make test`)
the same code runs on 4 x 4 pixels at a few samples. Without bpy the test skips with the reason.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from bssrdf_api.scene import load_scene
from impl_cycles import render as cycles
from impl_cycles.install import unavailable
from impl_numpy.render import render as fast_render
from reference.profile import parse_profile
from reference.strategy import Strategy
from tools.stage_costs import stage_costs, stage_groups

SUITE = tomllib.loads((Path(__file__).parents[2] / "suites" / "cycles.toml").read_text())["groups"][0]
PROFILE = SUITE["profiles"][0]
FAST, MODEL = "mis-uniform/mis/all", "cycles-5.0"
LOW, HIGH, PIXELS = 256, 4096, 16
CYCLES_ROUNDS, FAST_ROUNDS = 2, 3
MODEL_TARGET = 1.25  # issue 28: cycles-5.0 within 1.25x of mis-uniform/mis/all


def _marginal(runs: dict, low: int, high: int, rounds: int) -> dict:
    """Per run: the marginal seconds per sample between `low` and `high` spp (each the least CPU time of
    `rounds`, the runs interleaved: the rounds least disturbed by other work), and the per-sample
    variance at `high`."""
    best = {}
    for _ in range(rounds):
        for key, run in runs.items():
            for spp in (low, high):
                seconds, samples, result = run(spp)
                if (key, spp) not in best or seconds < best[key, spp][0]:
                    best[key, spp] = seconds, samples, result
    out = {}
    for key in runs:
        (t0, n0, _), (t1, n1, result) = best[key, low], best[key, high]
        out[key] = (t1 - t0) / (n1 - n0), float(np.mean(result.var[result.mask]) * result.spp)
    return out


def _cycles(scene, profile):
    def run(spp):
        r = cycles.render(scene, profile, None, spp, 0, threads=1)
        return r.extra["render_cpu_seconds"], int(r.mask.sum()) * spp, r
    return run


def _fast(scene, profile, name):
    strategy = Strategy.parse(name)
    fast_render(scene, profile, strategy, 2, 0, threads=1)  # meshes built, compiled code loaded

    def run(spp):
        r = fast_render(scene, profile, strategy, spp, 0, threads=1)
        return r.extra["job_cpu_seconds"], int(r.mask.sum()) * spp, r
    return run


def _ratio(a: float, b: float) -> float:
    """a / b, NaN where b is not positive (a marginal time lost in noise: only at `make test`'s few samples)."""
    return a / b if b > 0 else float("nan")


def _costliest(slow: dict, fast: dict) -> str:
    """The stage group whose ns per sample grows most from `fast` to `slow`."""
    return max((g for g in slow if g != "total"), key=lambda g: slow[g] - fast.get(g, 0.0))


def measure(scene_name: str, low: int, high: int, pixels: int, repeats: int) -> dict:
    """Every figure of one scene (module docstring)."""
    scene, profile = load_scene(scene_name).with_resolution((pixels, pixels)), parse_profile(PROFILE)
    times = _marginal({"cycles": _cycles(scene, profile)}, low, high, CYCLES_ROUNDS)
    times.update(_marginal({name: _fast(scene, profile, name) for name in (FAST, MODEL)}, low, high, FAST_ROUNDS))
    stages = {name: stage_groups(stage_costs(scene_name, PROFILE, Strategy.parse(name), repeats))
              for name in (FAST, MODEL)}
    out = {"profile": PROFILE, "low_spp": low, "high_spp": high}
    for key, (seconds, variance) in times.items():
        out[f"{key}_us_per_sample"] = 1e6 * seconds
        out[f"{key}_ttuv_us"] = 1e6 * seconds * variance
    out["fast_over_cycles"] = _ratio(times[FAST][0], times["cycles"][0])
    out["model_over_fast"] = _ratio(times[MODEL][0], times[FAST][0])
    out["fast_ttuv_over_cycles"] = _ratio(out[f"{FAST}_ttuv_us"], out["cycles_ttuv_us"])
    out["stages_ns_per_sample"] = {name: {g: round(v, 1) for g, v in s.items()} for name, s in stages.items()}
    missed = []
    if out["fast_over_cycles"] > 1.0:
        fast_stages = stages[FAST]
        top = max((g for g in fast_stages if g != "total"), key=fast_stages.get)
        missed.append(f"fast path slower than Cycles: its costliest stage is {top}")
    if out["model_over_fast"] > MODEL_TARGET:
        missed.append(f"cycles-5.0 over {MODEL_TARGET}x mis-uniform/mis/all: "
                      f"{_costliest(stages[MODEL], stages[FAST])} costs the difference")
    out["missed"] = missed
    return out


@pytest.mark.parametrize("scene_name", SUITE["scenes"])
def test_cycles_beside_the_fast_path(benchmark, scene_name):
    """Both targets of issue 28 item 5 on one scene, as ratios in ``extra_info``."""
    reason = unavailable()
    if reason is not None:
        pytest.skip(f"real Cycles cannot run here: {reason}")
    small = benchmark.disabled
    args = (16, 32, 4, 1) if small else (LOW, HIGH, PIXELS, 5)
    figures = benchmark.pedantic(lambda: measure(scene_name, *args), rounds=1, iterations=1)
    benchmark.extra_info.update(figures)
    assert all(np.isfinite(figures[f"{k}_ttuv_us"]) for k in ("cycles", FAST, MODEL)), figures
