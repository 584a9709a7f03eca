"""Measure the peer strategies against the talk's own on the Embree implementation (issue 8).

    python -m tools.peers_measure [--spp 256] [--resolution 64] [--seed 0] [--threads N]

For every scene (plane, sphere, corner, slab), profile (gaussian:v=0.01, skin)
and strategy (pbrt-v3, cycles-2.8, appleseed, mis-uniform/mis/all,
mis-pbrt/mis/all) it renders the camera view and prints one Markdown row:

- bias: the image-mean error against `reference.exact.exact_image`, per channel, in % of
  the exact image mean, ± its standard error (`metrics.bias.image_error`: from the batch
  means when the render has them, else ``sqrt(sum var) / n`` with pixels independent);
- z: the channel with the largest |bias| / se, in bold beyond the Šidák bound that keeps
  the family-wise false-positive rate of all rows' channel tests at 1%;
- variance: the mean over the seen pixel-channels of the variance of the pixel mean;
- wall s: the render's wall time (mesh built beforehand by a 2-spp warm-up render);
  CPU s: the CPU time of its tile jobs (less sensitive to other load on a shared machine);
- TTUV: variance x seconds (time to unit variance, lower is better), for both times.

The numbers are the metrics stage's own (`metrics.bias.image_error`,
`metrics.job.variance_mean` and `ttuv`), per channel where the report pools them.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import PEERS, Strategy
from metrics.bias import image_error
from metrics.job import ttuv, variance_mean
from metrics.sidak import sidak_z

SCENES = ("plane", "sphere", "corner", "slab")
PROFILES = ("gaussian:v=0.01", "skin")
STRATEGIES = PEERS + ("mis-uniform/mis/all", "mis-pbrt/mis/all")
FAMILY_ALPHA = 0.01
Z_BOUND = sidak_z(FAMILY_ALPHA, 3 * len(SCENES) * len(PROFILES) * len(STRATEGIES))  # every channel test of the table


def measure_row(scene, profile, exact, mask, strategy, spp, seed, threads) -> dict:
    result = render(scene, profile, Strategy.parse(strategy), spp, seed, threads=threads)
    assert np.array_equal(result.mask, mask), "the embree mask differs from the exact image's"
    err = image_error(result.mean, result.var, exact, mask, result.spp, batches=result.batches)
    rel, rel_se = err.d / err.ref_level, np.sqrt(np.diag(err.cov)) / err.ref_level
    variance = variance_mean(result.var, mask)
    worst = int(np.argmax(np.abs(rel / rel_se)))
    cpu = result.extra["job_cpu_seconds"]
    return {"scene": scene.name, "profile": profile.name, "strategy": strategy, "bias": rel, "se": rel_se,
            "z": float(rel[worst] / rel_se[worst]), "variance": variance, "seconds": result.seconds,
            "cpu_seconds": cpu, "ttuv": ttuv(variance, result.seconds), "ttuv_cpu": ttuv(variance, cpu)}


def format_row(row) -> str:
    if np.allclose(row["bias"], row["bias"][0], rtol=0, atol=1e-15):
        bias = f"{100 * row['bias'][0]:+.3f} ± {100 * row['se'][0]:.3f}"
    else:
        bias = " / ".join(f"{100 * b:+.2f} ± {100 * s:.2f}" for b, s in zip(row["bias"], row["se"]))
    z = f"{row['z']:+.1f}"
    if abs(row["z"]) > Z_BOUND:
        z = f"**{z}**"
    return (f"| {row['scene']} | {row['profile']} | {row['strategy']} | {bias} | {z} | {row['variance']:.3e} | "
            f"{row['seconds']:.2f} | {row['cpu_seconds']:.2f} | {row['ttuv']:.3e} | {row['ttuv_cpu']:.3e} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.peers_measure", description=__doc__.split("\n")[0])
    parser.add_argument("--spp", type=int, default=256)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)
    print(f"embree, {args.resolution}x{args.resolution}, {args.spp} spp, seed {args.seed}; "
          "bias in % of the exact image mean (R / G / B when they differ), ± 1 standard error; "
          f"**z**: |z| > {Z_BOUND:.2f} (Šidák, {FAMILY_ALPHA:.0%} family-wise)\n")
    print("| scene | profile | strategy | bias % | z | mean variance | wall s | CPU s | TTUV wall | TTUV CPU |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in SCENES:
        scene = load_scene(name).with_resolution((args.resolution, args.resolution))
        for spec in PROFILES:
            profile = parse_profile(spec)
            exact, mask = exact_image(scene, profile)
            render(scene, profile, Strategy.parse(STRATEGIES[-1]), 2, args.seed, threads=args.threads)  # warm-up
            for strategy in STRATEGIES:
                print(format_row(measure_row(scene, profile, exact, mask, strategy, args.spp, args.seed,
                                             args.threads)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
