"""The null rate of the report's test of Cycles against our model (reports/html/cycles.py, `against_model`).

    .venv/bin/python docs/measured/cycles-pair-null.py [--seeds 100] [--cycles-pairs 30]

Known nulls, 16 x 16 px, Color 0.8, Radius 1, Scale 1: (a) the fast path's `cycles-5.0` at 256 spp
against itself at 2048 spp on another seed, on the slab and the sphere (the cycles suite's 8x); (b) real Cycles at 256 spp
against real Cycles at 256 spp on another seed, on the slab (its variance from 16 independent renders).
Prints the share of p-values below 0.01 and 0.05 and a KS test of their uniformity. Power: a model 2%
bright (its image x 1.02) against the same pairs.
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np
from scipy import stats

from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy
from reports.html.cycles import against_model

PROFILE = parse_profile("cycles-burley:color=0.8,radius=1,scale=1")


def images(result):
    return SimpleNamespace(mean=result.mean, var=result.var, mask=result.mask, batches=result.batches)


def scaled(im, k):
    return SimpleNamespace(mean=im.mean * k, var=im.var * k * k, mask=im.mask, batches=None)


def summary(name, p, p_mut):
    p, p_mut = np.asarray(p), np.asarray(p_mut)
    print(f"{name}: n={len(p)}  P(p<0.01)={np.mean(p < 0.01):.3f}  P(p<0.05)={np.mean(p < 0.05):.3f}  "
          f"KS p={stats.kstest(p, 'uniform').pvalue:.3f}  | model x1.02: P(p<0.01)={np.mean(p_mut < 0.01):.3f}",
          flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--cycles-pairs", type=int, default=30)
    args = parser.parse_args(argv)
    model = Strategy.parse("cycles-5.0")
    for name in ("slab", "sphere"):
        scene = load_scene(name).with_resolution((16, 16))
        p, p_mut = [], []
        for seed in range(args.seeds):
            a = images(render(scene, PROFILE, model, 256, seed, threads=1))
            b = images(render(scene, PROFILE, model, 2048, 10_000 + seed, threads=1))
            p.append(against_model(a, 256, b).get("bias_p_sidak", np.nan))
            p_mut.append(against_model(a, 256, scaled(b, 1.02)).get("bias_p_sidak", np.nan))
        summary(f"fast path cycles-5.0 256 vs 2048 spp, {name}", p, p_mut)
    if args.cycles_pairs:
        import impl_cycles.render as cycles

        scene = load_scene("slab").with_resolution((16, 16))
        p, p_mut = [], []
        for k in range(args.cycles_pairs):
            a = images(cycles.render(scene, PROFILE, None, 256, 2 * k, threads=1))
            b = images(cycles.render(scene, PROFILE, None, 256, 2 * k + 1, threads=1))
            p.append(against_model(a, 256, b).get("bias_p_sidak", np.nan))
            p_mut.append(against_model(a, 256, scaled(b, 1.02)).get("bias_p_sidak", np.nan))
        summary("real Cycles 256 vs 256 spp, slab", p, p_mut)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
