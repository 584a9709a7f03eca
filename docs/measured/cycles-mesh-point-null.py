"""The null rate of `tests/test_cycles.py::test_a_point_estimate_on_a_mesh_is_our_models`.

    .venv/bin/python docs/measured/cycles-mesh-point-null.py [--seeds 20]

On the built-in crease, at the centre of face 0: real Cycles' point estimate (1024 spp) against the
fast path's `cycles-5.0` (4096 spp), Color 0.8, Radius 1, Scale 0.1, on seeds other than the test's (1).
Prints z = (Cycles - model) / sqrt(se_c^2 + se_m^2) per seed, their spread, and how many seeds the test's
rule |z| < 4 fails.
"""

from __future__ import annotations

import argparse

import numpy as np

import impl_cycles.render as cycles
from bssrdf_api.scene import load_scene
from impl_numpy.render import estimate_point
from reference.profile import parse_profile
from reference.strategy import Strategy

SPEC = "cycles-burley:color=0.8,radius=1,scale=0.1"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args(argv)
    scene, profile = load_scene("crease"), parse_profile(SPEC)
    point = scene.object.vertices[scene.object.faces[0]].mean(axis=0)
    zs = []
    for seed in range(2, 2 + args.seeds):
        model = estimate_point(scene, profile, Strategy.parse("cycles-5.0"), point, 4096, seed)
        est = cycles.estimate_point(scene, profile, None, point, 1024, seed)
        z = float((est.value[0] - model.value[0]) / np.hypot(est.stderr[0], model.stderr[0]))
        zs.append(z)
        print(f"seed {seed}: Cycles {est.value[0]:.5f} ± {est.stderr[0]:.5f}, model {model.value[0]:.5f} "
              f"± {model.stderr[0]:.5f}, z {z:+.2f}", flush=True)
    zs = np.array(zs)
    print(f"{len(zs)} seeds: mean z {zs.mean():+.2f}, sd {zs.std(ddof=1):.2f}, max |z| {np.abs(zs).max():.2f}, "
          f"|z| >= 4 in {int(np.sum(np.abs(zs) >= 4))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
