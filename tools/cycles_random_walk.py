"""Cycles' RANDOM_WALK against the Mitsuba ground truth of the same medium (docs/cycles.md).

    python -m tools.cycles_random_walk [--spp 4096] [--gt-spp 4096] [--seed 0] [--scenes plane,slab,sphere]
    python -m tools.cycles_random_walk seeds [--seeds 8] [--spp 1024 --gt-spp 1024]   # the plane, independent pairs
    python -m tools.cycles_random_walk lit --spp 16384 --gt-spp 65536   # the fully lit plane, precisely

For every scene (16 x 16 px) and medium (`MEDIA`: cycles-random-walk specs) it renders Cycles' own
walk (impl_cycles: 16 independent renders) and three Mitsuba volpath ground truths of the medium the
node's remap gives (bssrdf_api.cycles_random_walk): behind Cycles' boundary (GGX refraction in,
Lambertian out, impl_mitsuba.cycles_boundary), the same with paths cut after Cycles'
`BSSRDF_MAX_BOUNCES` flights (`max_depth`), and behind an index-matched (null) boundary. Cycles is
judged against the first and the second by the harness's own bias test (metrics.job.bias_metrics
against a noisy reference: Welch t per distinct channel, Šidák), with its verdict and MDB
(metrics.verdict); each ground truth and Cycles are given as image-mean ratios over the first, ±
their standard error; "worst pixel" tests them pixel for pixel (`worst_pixel`). `seeds` measures
that test's false-positive rate on independent pairs, `lit` the cap (and Anisotropy 0.5) on the
fully lit plane at high precision.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np
from scipy import stats

import impl_cycles.render as cycles
from bssrdf_api.cycles_random_walk import BSSRDF_MAX_BOUNCES, parse_random_walk
from bssrdf_api.scene import load_scene
from impl_mitsuba.ground_truth import render_ground_truth
from impl_mitsuba.medium import parse_medium
from metrics.job import bias_metrics
from metrics.sidak import sidak_p
from metrics.verdict import job_verdict
from tools.cycles_checks import edited_scene

SCENES = ("plane", "slab", "sphere")
# each medium with the ground truths it is compared with besides Cycles' boundary: "capped" (paths
# cut as Cycles cuts them) and "null" (an index-matched boundary)
MEDIA = {"cycles-random-walk:color=0.8,radius=1,scale=1": ("capped", "null"),  # the node's IOR 1.4, Roughness 1
         "cycles-random-walk:color=0.8,radius=1:0.2:0.1,scale=1": ("capped",),
         "cycles-random-walk:color=0.8,radius=1,scale=1,ior=1.01,roughness=0": ("null",)}  # Cycles' least IOR, smooth
RESOLUTION = (16, 16)
# the plane's ground truth is one row, repeated (impl_mitsuba.strip): 4 times the samples, a quarter of the cost
GT_SPP_FACTOR = {"plane": 4}
# Cycles keeps a walk of at most 255 scatterings (256 flights); volpath's max_depth D keeps light
# through D - 1 interactions, here the entry, the scatterings and the exit: D = 255 + 2
CAPPED_DEPTH = BSSRDF_MAX_BOUNCES + 1


def ground_truth(scene, spec, spp, seed, max_depth=-1):
    """The ground truth of `spec`'s medium, one grey render per distinct channel: volpath samples a
    chromatic medium's distances by one channel without spectral MIS, whose weights have no bound
    (the plane's red channel with Radius 1:0.2:0.1 moved by a factor of about 3 between renders at
    2048 spp); light of one channel never meets another's coefficients, so the grey renders are that
    image."""
    medium = parse_medium(spec)
    parts = []
    for c in sorted(set(range(3)) if len(set(medium.sigma_t.tolist())) > 1 else [0]):
        grey = replace(medium, sigma_t=np.full(3, medium.sigma_t[c]), albedo=np.full(3, medium.albedo[c]))
        parts.append((c, render_ground_truth(scene, grey, spp, seed, cache_dir="default", max_depth=max_depth)))
    if len(parts) == 1:
        return parts[0][1]
    mean, var = (np.stack([getattr(r, key)[..., c] for c, r in parts], axis=-1) for key in ("mean", "var"))
    return replace(parts[0][1], mean=mean, var=var)


def compare(cyc, gt, mask) -> tuple[dict, str]:
    """The bias test of Cycles against the ground truth `gt`: its metrics and its verdict's text."""
    row = bias_metrics(cyc, gt.mean, mask, ref_var=gt.var)
    return row, job_verdict(dict(row, spp=cyc.spp, status="ok")).text


def worst_pixel(cyc, gt, mask, chans) -> float:
    """Pixel for pixel: the Šidák p-value of the largest |t| over the masked pixels and distinct
    channels, t = (Cycles - GT) / sqrt(both variances), on Student's t with the 16 renders' 15 dof
    (conservative where the ground truth's variance, of thousands of dof, has a share). A repeated
    row's variance is its own (`impl_mitsuba.strip`); Šidák holds for correlated pixels."""
    shared = int(gt.extra.get("strip", {}).get("rows_sharing_samples", 1))
    d = (cyc.mean - gt.mean)[mask][:, chans]
    v = (cyc.var + gt.var / shared)[mask][:, chans]
    keep = v > 0
    t = np.abs(d[keep]) / np.sqrt(v[keep])
    p = 2 * stats.t.sf(t, cyc.batches.shape[2] - 1)
    return sidak_p(float(p.min()), int(keep.sum())) if keep.any() else math.nan


def ratio(a, b, mask) -> tuple[np.ndarray, np.ndarray]:
    """Image mean of `a` over that of `b` per channel, and its standard error (both images' variance)."""
    n = mask.sum()
    ma, mb = a.mean[mask].mean(axis=0), b.mean[mask].mean(axis=0)
    va, vb = a.var[mask].sum(axis=0) / n**2, b.var[mask].sum(axis=0) / n**2
    r = ma / mb
    return r, r * np.sqrt(va / ma**2 + vb / mb**2)


def channels(spec) -> list[int]:
    """The distinct channels of a medium (a grey one: R only)."""
    radius = parse_random_walk(spec).radius
    return [0] if len(set(radius)) == 1 else [0, 1, 2]


def table(scenes, spp, base_spp, seed) -> None:
    print("| scene | medium | ch | Cycles / GT | p | verdict | MDB | worst pixel: p | GT cut at 256 flights / GT "
          "| Cycles against the cut GT: p | verdict | worst pixel: p | GT null boundary / GT |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in scenes:
        scene = load_scene(name).with_resolution(RESOLUTION)
        gt_spp = base_spp * GT_SPP_FACTOR.get(name, 1)
        for spec, others in MEDIA.items():
            cyc = cycles.render_random_walk(scene, parse_random_walk(spec), spp, seed)
            gt = ground_truth(scene, spec, gt_spp, seed)
            mask = cyc.mask & gt.mask
            row, verdict = compare(cyc, gt, mask)
            chans = channels(spec)
            cells = [f"{row.get('bias_p_sidak', math.nan):.3g} | {verdict} | {row.get('bias_mdb', math.nan):.2%} "
                     f"| {worst_pixel(cyc, gt, mask, chans):.3g}"]
            ratios = [ratio(cyc, gt, mask)]
            if "capped" in others:
                capped = ground_truth(scene, spec, gt_spp, seed + 1, max_depth=CAPPED_DEPTH)
                ratios.append(ratio(capped, gt, mask))
                row_c, verdict_c = compare(cyc, capped, mask)
                cells.append(f"{row_c.get('bias_p_sidak', math.nan):.3g} | {verdict_c} "
                             f"| {worst_pixel(cyc, capped, mask, chans):.3g}")
            else:
                ratios.append(None)
                cells.append("– | – | –")
            ratios.append(ratio(ground_truth(scene, spec + ",boundary=null", gt_spp, seed + 2), gt, mask)
                          if "null" in others else None)
            short = spec.split(":", 1)[1]
            for c in chans:
                r = ["–" if x is None else f"{x[0][c]:.4f} ± {x[1][c]:.4f}" for x in ratios]
                print(f"| {name} | `{short}` | {'RGB'[c]} | {r[0]} | {cells[0]} | {r[1]} | {cells[1]} | {r[2]} |",
                      flush=True)


def seeds(count, spp, gt_spp) -> None:
    """The grey plane, its step moved to x = 0.5 (so that the image mean depends on the medium's
    mean free path, tests/test_cycles_random_walk.py), on `count` independent pairs (Cycles seed
    100 + k, ground truth cut at 256 flights as Cycles cuts its walks, seed k): how often the test
    raises the alarm where both render the same light."""
    scene = edited_scene(edge_x=0.5)
    spec = next(iter(MEDIA))
    print("| seed (Cycles, GT) | Cycles / GT | p (Šidák) | verdict |")
    print("|---|---|---|---|")
    alarms = 0
    for seed in range(count):
        gt = ground_truth(scene, spec, gt_spp * GT_SPP_FACTOR["plane"], seed, max_depth=CAPPED_DEPTH)
        cyc = cycles.render_random_walk(scene, parse_random_walk(spec), spp, 100 + seed)
        mask = cyc.mask & gt.mask
        row, verdict = compare(cyc, gt, mask)
        r, s = ratio(cyc, gt, mask)
        alarms += row.get("bias_detected", 0) == 1
        p = row.get("bias_p_sidak", math.nan)
        print(f"| {100 + seed}, {seed} | {r[0]:.4f} ± {s[0]:.4f} | {p:.3g} | {verdict} |", flush=True)
    print(f"\n{alarms} of {count} pairs raise the alarm at the test's level 1%.")


LIT_MEDIA = ("cycles-random-walk:color=0.8,radius=1,scale=1,ior=1.01,roughness=0",
             "cycles-random-walk:color=0.8,radius=1,scale=1,ior=1.01,roughness=0,anisotropy=0.5")


def lit(spp, gt_spp) -> None:
    """The fully lit plane (no occluder), smooth IOR 1.01 (the entry straight in), isotropic and
    g = 0.5 (Cycles' walk turns isotropic after 9 scatterings, similarity theory): Cycles against the
    ground truth and against the one cut at 256 flights, at high precision."""
    scene = edited_scene(occluders=False)
    print(f"{scene.name} without occluder: Cycles {spp} spp, ground truths {gt_spp} spp (one row, repeated)\n")
    print("| medium | against | its image mean | Cycles / it | p (Šidák) | verdict | MDB |")
    print("|---|---|---|---|---|---|---|")
    for spec in LIT_MEDIA:
        short = spec.split(":", 1)[1]
        cyc = cycles.render_random_walk(scene, parse_random_walk(spec), spp, 5)
        print(f"| `{short}` | (Cycles) | {cyc.mean[cyc.mask].mean():.6f} | | | | |")
        for label, seed, depth in (("GT", 7, -1), ("GT cut at 256 flights", 8, CAPPED_DEPTH)):
            gt = ground_truth(scene, spec, gt_spp, seed, max_depth=depth)
            mask = cyc.mask & gt.mask
            row, verdict = compare(cyc, gt, mask)
            r, s = ratio(cyc, gt, mask)
            print(f"| `{short}` | {label} | {gt.mean[mask].mean():.6f} | {r[0]:.5f} ± {s[0]:.5f} "
                  f"| {row.get('bias_p_sidak', math.nan):.2g} | {verdict} | {row.get('bias_mdb', math.nan):.2%} |",
                  flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="table", choices=("table", "seeds", "lit"))
    parser.add_argument("--spp", type=int, default=4096, help="Cycles' samples per pixel (16 renders)")
    parser.add_argument("--gt-spp", type=int, default=4096,
                        help="the ground truths' samples per pixel (the plane's: 4 times this)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--scenes", default=",".join(SCENES))
    args = parser.parse_args(argv)
    if args.what == "seeds":
        seeds(args.seeds, args.spp, args.gt_spp)
    elif args.what == "lit":
        lit(args.spp, args.gt_spp)
    else:
        table(args.scenes.split(","), args.spp, args.gt_spp, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
