"""Real Cycles beside the fast path on the Cycles suite's scenes, both issue 28 speed targets (docs/cycles.md).

    python -m tools.cycles_speed [--scenes plane,...] [--low 256] [--high 4096]

Per scene of `suites/cycles.toml`, on its first (grey) profile, 16 x 16 pixels, one thread, in one run:

- the marginal CPU time per sample of real Cycles (`impl_cycles`: its renders' CPU time, without
  Blender's start-up and scene build), of the fast path's ``mis-uniform/mis/all`` and of our model
  ``cycles-5.0`` (their tile jobs' CPU time): the difference between `HIGH` and `LOW` spp over the
  difference in samples, each time the least of a few interleaved rounds;
- TTUV, time to unit variance: that time per sample x the per-sample variance of the pixel values
  (the variance of the mean x spp, averaged over the seen pixels and channels, at `HIGH` spp), and
  that per-sample variance at `LOW` over the one at `HIGH` (``variance_low_over_high``): 1 for
  independent samples (ours), above 1 where Cycles' QMC sampler makes the variance of the mean fall
  faster than 1 / spp (its TTUV then holds at `HIGH` spp only); the fast path's probe rays per sample;
- the two targets as ratios: ``fast_over_cycles`` (at most 1) and ``model_over_fast`` (at most 1.25);
- the per-stage thread CPU time of both strategies (`tools.stage_costs`, grouped by what the stage
  does), and, where a target is missed, the stage that costs the difference (``missed``).

`tests/benchmarks/test_cycles_speed.py` runs `measure` in `make bench`; this prints the same figures as
Markdown tables (docs/measured/cycles-speed.md).
"""

from __future__ import annotations

import argparse
import tomllib
from importlib import resources

import numpy as np

from bssrdf_api.scene import load_scene
from impl_cycles import render as cycles
from impl_numpy.render import render as fast_render
from reference.profile import parse_profile
from reference.strategy import Strategy
from tools.stage_costs import STAGE_GROUPS, stage_costs, stage_groups

SUITE = tomllib.loads(resources.files("suites").joinpath("cycles.toml").read_text())["groups"][0]
PROFILE = SUITE["profiles"][0]
FAST, MODEL = "mis-uniform/mis/all", "cycles-5.0"
LOW, HIGH, PIXELS = 256, 16384, 16  # Cycles' fixed cost per render call (sync, BVH) varies: a wide spp span
CYCLES_ROUNDS, FAST_ROUNDS = 2, 3
MODEL_TARGET = 1.25  # issue 28: cycles-5.0 within 1.25x of mis-uniform/mis/all


def _marginal(runs: dict, low: int, high: int, rounds: int) -> dict:
    """Per run: the marginal seconds per sample between `low` and `high` spp (each the least CPU time of
    `rounds`, the runs interleaved: the rounds least disturbed by other work), and the per-sample
    variance at `high` and at `low`, and the probe rays per sample at `high` (0: Cycles does not say)."""
    best = {}
    for _ in range(rounds):
        for key, run in runs.items():
            for spp in (low, high):
                seconds, samples, result = run(spp)
                if (key, spp) not in best or seconds < best[key, spp][0]:
                    best[key, spp] = seconds, samples, result
    out = {}
    for key in runs:
        (t0, n0, r0), (t1, n1, r1) = best[key, low], best[key, high]
        variances = (float(np.mean(r.var[r.mask]) * r.spp) for r in (r1, r0))
        out[key] = (t1 - t0) / (n1 - n0), *variances, r1.probe_rays / n1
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


def measure(scene_name: str, low: int = LOW, high: int = HIGH, pixels: int = PIXELS, repeats: int = 5,
            points: int = 8192, rounds: tuple[int, int] = (CYCLES_ROUNDS, FAST_ROUNDS)) -> dict:
    """Every figure of one scene (module docstring); `repeats` calls on `points` shading points per
    strategy for the stage timings, `rounds` those of Cycles and of the fast path."""
    scene, profile = load_scene(scene_name).with_resolution((pixels, pixels)), parse_profile(PROFILE)
    times = _marginal({"cycles": _cycles(scene, profile)}, low, high, rounds[0])
    times.update(_marginal({name: _fast(scene, profile, name) for name in (FAST, MODEL)}, low, high, rounds[1]))
    stages = {name: stage_groups(stage_costs(scene_name, PROFILE, Strategy.parse(name), repeats, points))
              for name in (FAST, MODEL)}
    out = {"profile": PROFILE, "low_spp": low, "high_spp": high}
    for key, (seconds, variance, variance_low, rays) in times.items():
        out[f"{key}_us_per_sample"] = 1e6 * seconds
        out[f"{key}_ttuv_us"] = 1e6 * seconds * variance
        out[f"{key}_variance_low_over_high"] = _ratio(variance_low, variance)
        if key != "cycles":
            out[f"{key}_probe_rays_per_sample"] = rays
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


COLUMNS = ("cycles_us_per_sample", f"{FAST}_us_per_sample", f"{MODEL}_us_per_sample", "fast_over_cycles",
           "model_over_fast", "cycles_ttuv_us", f"{FAST}_ttuv_us", f"{MODEL}_ttuv_us", "fast_ttuv_over_cycles",
           "cycles_variance_low_over_high", f"{MODEL}_variance_low_over_high", f"{FAST}_probe_rays_per_sample",
           f"{MODEL}_probe_rays_per_sample")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default=",".join(SUITE["scenes"]))
    parser.add_argument("--low", type=int, default=LOW)
    parser.add_argument("--high", type=int, default=HIGH)
    args = parser.parse_args(argv)
    rows = {name: measure(name, args.low, args.high) for name in args.scenes.split(",")}
    print(f"{PROFILE}, {PIXELS} x {PIXELS} px, one thread, {args.low} and {args.high} spp; us per sample, TTUV in us\n")
    print("| scene | " + " | ".join(COLUMNS) + " | missed |")
    print("|---|" + "---|" * (len(COLUMNS) + 1))
    for name, f in rows.items():
        print(f"| {name} | " + " | ".join(f"{f[c]:.3g}" for c in COLUMNS) + f" | {'; '.join(f['missed']) or '-'} |")
    print("\nthread CPU ns per sample by stage (`tools.stage_costs`, 8192 points of the full image)\n")
    print("| scene | strategy | " + " | ".join(STAGE_GROUPS) + " | total |")
    print("|---|---|" + "---|" * (len(STAGE_GROUPS) + 1))
    for name, f in rows.items():
        for strategy, stages in f["stages_ns_per_sample"].items():
            print(f"| {name} | {strategy} | " + " | ".join(f"{stages[g]:.0f}" for g in (*STAGE_GROUPS, "total")) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
