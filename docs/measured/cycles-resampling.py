"""Per-sample variance of `cycles-5.0` (fast path) with Cycles' one-of-four resampling against the sum of its
kept hits (the model before it, same expectation): 16 x 16 px at 1024 spp, both profiles of suites/cycles.toml.

    .venv/bin/python docs/measured/cycles-resampling.py
"""
import tomllib
from importlib import resources

import numpy as np
from bssrdf_api.scene import load_scene
from impl_numpy import peer_cycles50
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy

suite = tomllib.loads(resources.files("suites").joinpath("cycles.toml").read_text())["groups"][0]
print("| scene | profile | per-sample variance, sum of the kept hits | one resampled hit | ratio |")
print("|---|---|---|---|---|")
for spec in suite["profiles"]:
    profile = parse_profile(spec)
    for name in suite["scenes"]:
        scene = load_scene(name).with_resolution((16, 16))
        out = []
        for resample in (False, True):
            if resample:
                del peer_cycles50.SHIPPED.resample  # back to the class's method
            else:
                peer_cycles50.SHIPPED.resample = None  # peers.peer_hits: no second choice, the sum
            r = render(scene, profile, Strategy.parse("cycles-5.0"), 1024, 1, threads=2)
            out.append(float(np.mean(r.var[r.mask]) * r.spp))
        ratio = out[1] / out[0] if out[0] > 0 else float("nan")
        print(f"| {name} | {spec} | {out[0]:.4g} | {out[1]:.4g} | {ratio:.3f} |", flush=True)
