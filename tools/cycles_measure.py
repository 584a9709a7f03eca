"""Real Cycles against the exact value of its own profile and against our model of it (docs/cycles.md).

    python -m tools.cycles_measure [--spp 1024] [--model-spp 1024] [--seed 0] [--scenes plane,slab,...]

For every scene and profile (Color 0.8 with a grey Radius 1 and Blender's default Radius 1/0.2/0.1,
Scale 1) it renders 16 x 16 pixels with Cycles (impl_cycles: 16 independent renders, each its own
seed) and with the fast path's `cycles-5.0` (Cycles' algorithm as read from its source) and
`cycles-5.0-area` (the same with Burley's radial densities replaced by area densities) and
`cycles-5.0-area-cut` (besides, a channel's pdf left out beyond its Rm), and prints
per channel the exact image mean and each image mean over it, ± its standard error from the batch
means (`metrics.bias.image_error`), and z of Cycles minus the model.
"""

from __future__ import annotations

import argparse

import numpy as np

import impl_cycles.render as cycles
from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from metrics.bias import image_error
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import Strategy

SCENES = ("plane", "slab-thin", "slab", "slab-thick", "corner", "sphere")
PROFILES = ("cycles-burley:color=0.8,radius=1,scale=1", "cycles-burley:color=0.8,radius=1:0.2:0.1,scale=1")
MODELS = ("cycles-5.0", "cycles-5.0-area", "cycles-5.0-area-cut")


def image_mean(result, exact, mask):
    """Image mean per channel and its standard error (batch means)."""
    err = image_error(result.mean, result.var, exact, mask, result.spp, batches=result.batches)
    return err.d + err.ref_level, np.sqrt(np.diag(err.cov)), err.ref_level


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--model-spp", type=int, default=1024)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenes", default=",".join(SCENES))
    args = parser.parse_args(argv)
    print("| scene | profile | ch | exact | Cycles / exact | cycles-5.0 / exact | cycles-5.0-area / exact | cycles-5.0-area-cut / exact | z (Cycles - model) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        scene = load_scene(name).with_resolution((16, 16))
        for spec in PROFILES:
            profile = parse_profile(spec)
            exact, mask = exact_image(scene, profile)
            got = {"cycles": image_mean(cycles.render(scene, profile, None, args.spp, args.seed, threads=1), exact, mask)}
            for model in MODELS:
                got[model] = image_mean(render(scene, profile, Strategy.parse(model), args.model_spp, args.seed,
                                               threads=1), exact, mask)
            for c in range(3):
                level = got["cycles"][2][c]
                cells = []
                for key in ("cycles",) + MODELS:
                    m, se = got[key][0][c], got[key][1][c]
                    cells.append(f"{m / level:.4f} ± {se / level:.4f}" if level > 0 else f"{m:.3g} ± {se:.2g} (abs)")
                (cm, cse), (mm, mse) = (got["cycles"][0][c], got["cycles"][1][c]), (got[MODELS[0]][0][c], got[MODELS[0]][1][c])
                z = (cm - mm) / np.hypot(cse, mse) if np.hypot(cse, mse) > 0 else float("nan")
                print(f"| {name} | {spec.split(':', 1)[1]} | {'RGB'[c]} | {level:.5g} | " + " | ".join(cells) + f" | {z:+.2f} |",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
