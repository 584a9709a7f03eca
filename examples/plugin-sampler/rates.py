"""How often the bias test flags each example strategy, over many seeds (docs/plugins.md).

    PYTHONPATH=examples/plugin-sampler python examples/plugin-sampler/rates.py [--seeds 200] [--spp 1024]

with the package installed (or registered, tests/plugins.py). Renders `slab`
with `skin` at 16 x 16 pixels for seeds 100, 101, ... with each strategy and
prints how many jobs the test at 1% flags and the relative bias over seeds.
"""

import argparse

import numpy as np

from bssrdf_api.registry import implementation
from bssrdf_api.scene import load_scene
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.strategy import Strategy
from metrics.job import job_metrics


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--scene", default="slab")
    args = parser.parse_args()
    scene, profile = load_scene(args.scene).with_resolution((16, 16)), parse_profile("skin")
    ref, mask = exact_image(scene, profile)
    for name in ("example-disk", "example-nocut"):
        impl, flagged, rel = implementation(name), 0, []
        for seed in range(100, 100 + args.seeds):
            result = impl.render(scene, profile, Strategy(), args.spp, seed, threads=1)
            m = job_metrics(result, ref, mask & result.mask)
            flagged += m["bias_detected"] == 1
            rel.append(m["bias"] / ref[mask].mean())
        print(f"{name}: flagged {flagged} of {args.seeds}, relative bias {np.mean(rel):+.4f} "
              f"(sd {np.std(rel):.4f}) at {args.spp} spp on {args.scene}")


if __name__ == "__main__":
    main()
