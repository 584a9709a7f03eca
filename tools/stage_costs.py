"""Thread CPU nanoseconds per sample of each stage of `sample_values`, one thread, on 8192 shading points.

    python -m tools.stage_costs [SCENE] [PROFILE] [STRATEGY] [--repeats 60] [--samples 8192]

A peer strategy (``cycles-5.0``, ...) is timed in its own stages (`impl_numpy.peers.peer_hits`: the
peer's ``sample_probes``, ``select`` as ``select_hits``, ``weigh``, ``resample``); `STAGE_GROUPS` names the stages both
paths share, so that two strategies' costs compare stage by stage (`stage_groups`).

`--samples 16` shows a batch's fixed cost (the line "sample_values, us per call").

Every stage function is wrapped with `time.thread_time()` around its call (the wrapper's own cost,
~0.3 us per call, falls on the stage); the points are the scene's seen pixels drawn at random,
one batch as a render's tiles hand it over. Stages nest (`probe_hits` holds `intersect`,
`_advance`, ...); "glue" lines are the parent's time outside its listed children. `moments.add`
is timed apart, on 32 pixels x 256 samples of uniform values (docs/embree.md "Where the time goes").
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

import impl_numpy.density as density
import impl_numpy.estimator as estimator
import impl_numpy.irradiance as irradiance
import impl_numpy.multi_hit as multi_hit
import impl_numpy.peers as peers
import impl_numpy.probes as probes
from bssrdf_api.scene import load_scene
from impl_numpy.bench import DEFAULT
from impl_numpy.moments import PixelMoments
from impl_numpy.primary import shading_points
from reference.profile import parse_profile
from reference.strategy import Strategy

# (module, function, parent): the stages timed; a parent's glue is its time less its children's
STAGES = [(estimator, "sample_probes", None), (probes, "_choices", "sample_probes"),
          (probes, "_radii", "sample_probes"), (probes, "_segments", "sample_probes"),
          (estimator, "probe_hits", None), (multi_hit, "_begin", "probe_hits"), (multi_hit, "intersect", "probe_hits"),
          (multi_hit, "_advance", "probe_hits"), (multi_hit, "_by_segment", "probe_hits"),
          (multi_hit, "_wrong_parity", "probe_hits"), (estimator, "select_hits", None),
          (estimator, "irradiance", None), (irradiance, "_shadow_rays", "irradiance"),
          (density, "hit_geometry", None), (density, "mis_terms", None), (density, "single_terms", None),
          (estimator, "_sum_hits", None), (peers, "probe_hits", None), (peers, "irradiance", None),
          (peers, "_sum_hits", None)]
# the peer module's own stages, (attribute, label): `peer_hits` calls them on the module
PEER_STAGES = [("sample_probes", "sample_probes"), ("select", "select_hits"), ("weigh", "weigh"),
               ("resample", "resample")]
# stages by what they do, in both paths: a SPEC strategy's hit_geometry + mis_terms is a peer's weigh
STAGE_GROUPS = {"probe sampling": ("sample_probes",), "Embree traversal": ("probe_hits",),
                "hit selection": ("select_hits", "resample"), "irradiance": ("irradiance",),
                "weighing": ("hit_geometry", "mis_terms", "single_terms", "weigh"), "sum": ("_sum_hits",),
                "glue": ("sample_values glue",)}


def _timed(function, label, totals):
    def wrapper(*args, **kwargs):
        start = time.thread_time()
        out = function(*args, **kwargs)
        totals[label] += time.thread_time() - start
        return out
    return wrapper


def stage_costs(scene_name: str, profile_spec: str, strategy: Strategy, repeats: int, samples: int = 8192) -> dict:
    """{stage: ns per sample}, with "sample_values" the whole call and "<parent> glue" lines."""
    scene, profile = load_scene(scene_name), parse_profile(profile_spec)
    points, normals, mask, ctx = shading_points(scene, profile)
    rng = np.random.default_rng(0)
    rows = rng.integers(0, int(mask.sum()), samples)
    P, frames = points[mask][rows], probes.shading_frames(normals[mask][rows])
    estimator.sample_values(ctx, strategy, P, frames, rng)  # compiles, or loads numba's cache
    totals = collections.Counter()
    wrapped = [(module, name, name) for module, name, _ in STAGES]
    if strategy.peer is not None:
        module = peers.PEER_MODULES[strategy.peer]
        wrapped += [(module, name, label) for name, label in PEER_STAGES if getattr(module, name, None) is not None]
    originals = [(module, name, getattr(module, name)) for module, name, _ in wrapped]
    try:
        for module, name, label in wrapped:
            setattr(module, name, _timed(getattr(module, name), label, totals))
        start = time.thread_time()
        for _ in range(repeats):
            estimator.sample_values(ctx, strategy, P, frames, rng)
        totals["sample_values"] = time.thread_time() - start
    finally:  # the stages unwrapped again: a caller in the same process times them as they are
        for module, name, function in originals:
            if isinstance(module, type(estimator)):
                setattr(module, name, function)
            else:
                delattr(module, name)  # a peer object's bound method, back to its class's
    moments, values = PixelMoments(np.arange(32), 256 * (repeats + 1)), rng.random((32, 256, 3))
    moments.add(values)  # compiles, or loads numba's cache
    start = time.thread_time()
    for _ in range(repeats):
        moments.add(values)
    totals["moments.add"] = time.thread_time() - start
    ns = {k: v / repeats / samples * 1e9 for k, v in totals.items() if v > 0}
    for parent in {p for *_, p in STAGES if p}:
        ns[f"{parent} glue"] = ns[parent] - sum(ns.get(n, 0.0) for _, n, p in STAGES if p == parent)
    top = dict.fromkeys([n for _, n, p in STAGES if p is None] + [label for _, label in PEER_STAGES])
    ns["sample_values glue"] = ns["sample_values"] - sum(ns.get(n, 0.0) for n in top)
    return ns


def stage_groups(ns: dict) -> dict:
    """`stage_costs`' ns per sample summed by `STAGE_GROUPS`, and "total" (the whole call)."""
    groups = {group: sum(ns.get(n, 0.0) for n in names) for group, names in STAGE_GROUPS.items()}
    return {**groups, "total": ns["sample_values"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default="sphere")
    parser.add_argument("profile", nargs="?", default="gaussian:v=0.01")
    parser.add_argument("strategy", nargs="?", default=DEFAULT.name)
    parser.add_argument("--repeats", type=int, default=60)
    parser.add_argument("--samples", type=int, default=8192)
    args = parser.parse_args()
    costs = stage_costs(args.scene, args.profile, Strategy.parse(args.strategy), args.repeats, args.samples)
    print(f"{args.scene} {args.profile} {args.strategy}: ns per sample, one thread, {args.samples} samples per call")
    print(f"  sample_values, us per call {costs['sample_values'] * args.samples / 1e3:7.1f}")
    for label, value in sorted(costs.items(), key=lambda kv: -kv[1]):
        print(f"  {label:22s} {value:7.1f}")


if __name__ == "__main__":
    main()
