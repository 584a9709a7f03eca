"""Measure the peer strategies against the talk's own on the Embree implementation (issue 8).

    python -m impl_numpy.peers_measure [--spp 256] [--resolution 64] [--seed 0] [--threads N]

For every scene (plane, sphere, corner, slab), profile (gaussian:v=0.01, skin)
and strategy (pbrt-v3, cycles-2.8, appleseed, mis-uniform/mis/all,
mis-pbrt/mis/all) it renders the camera view and prints one Markdown row:

- bias: the image-mean error against `reference.exact.exact_image`, per channel, in % of
  the exact image mean, ± its standard error ``sqrt(sum var) / n`` (pixels independent);
- z: the channel with the largest |bias| / se, in bold beyond the Šidák bound that keeps
  the family-wise false-positive rate of all rows' channel tests at 1%;
- variance: the mean over the seen pixel-channels of the variance of the pixel mean;
- wall s: the render's wall time (mesh built beforehand by a 2-spp warm-up render);
  CPU s: the CPU time of its tile jobs (less sensitive to other load on a shared machine);
- TTUV: variance x seconds (time to unit variance, lower is better), for both times.

These are the definitions of reports/metrics.py (`bias`, `variance_mean`,
`ttuv`), recomputed here because an implementation does not import the
metrics stage.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy import stats

from impl_numpy.render import render
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import PEERS, Strategy
from bssrdf_api.scene import load_scene, parse_scene

SCENES = ("plane", "sphere", "corner", "slab")
PROFILES = ("gaussian:v=0.01", "skin")
STRATEGIES = PEERS + ("mis-uniform/mis/all", "mis-pbrt/mis/all")
FAMILY_ALPHA = 0.01
# Šidák over every channel test of the table.
Z_BOUND = stats.norm.isf((1.0 - (1.0 - FAMILY_ALPHA) ** (1.0 / (3 * len(SCENES) * len(PROFILES) * len(STRATEGIES)))) / 2)


def at_resolution(name: str, pixels: int):
    """A built-in scene with its camera at pixels x pixels (same view)."""
    data = json.loads(json.dumps(load_scene(name).canonical))
    data["camera"]["resolution"] = [pixels, pixels]
    return parse_scene(data, source=f"{name}@{pixels}")


def image_bias(mean, var, exact, mask):
    """Per-channel image-mean bias and its standard error, relative to the exact image mean: (3,), (3,)."""
    n = mask.sum()
    level = exact[mask].mean(axis=0)
    b = (mean[mask] - exact[mask]).mean(axis=0)
    se = np.sqrt(var[mask].sum(axis=0)) / n
    return b / level, se / level


def measure_row(scene, profile, exact, mask, strategy, spp, seed, threads) -> dict:
    result = render(scene, profile, Strategy.parse(strategy), spp, seed, threads=threads)
    assert np.array_equal(result.mask, mask), "the embree mask differs from the exact image's"
    rel, rel_se = image_bias(result.mean, result.var, exact, mask)
    variance = float(result.var[mask].mean())
    worst = int(np.argmax(np.abs(rel / rel_se)))
    cpu = result.extra["job_cpu_seconds"]
    return {"scene": scene.name, "profile": profile.name, "strategy": strategy, "bias": rel, "se": rel_se,
            "z": float(rel[worst] / rel_se[worst]), "variance": variance, "seconds": result.seconds,
            "cpu_seconds": cpu, "ttuv": variance * result.seconds, "ttuv_cpu": variance * cpu}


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
    parser = argparse.ArgumentParser(prog="python -m impl_numpy.peers_measure", description=__doc__.split("\n")[0])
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
        scene = at_resolution(name, args.resolution)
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
