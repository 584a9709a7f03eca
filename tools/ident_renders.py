"""A hash of every array of 192 renders (6 scenes x 4 profiles x 8 strategies, peers included; 24 x 24,
37 spp: a batch of 32 and one of 5) and their probe + Embree shadow-ray counts, one line each.

    python -m tools.ident_renders > new.txt

Bit-identity of two commits: run it in each tree (against an older tree as a file) and compare the
hash columns,

    (cd ../old && PYTHONPATH=$PWD ../main/.venv/bin/python ../main/tools/ident_renders.py) > old.txt

appleseed's 12 lines with cubic and Burley lobes are its InputError (it models Gaussian lobes only).
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np

from bssrdf_api.scene import load_scene
from impl_numpy.render import render
from reference.profile import parse_profile
from reference.strategy import Strategy

SCENES = ["plane", "sphere", "corner", "slab", "slab-thin", "slab-thick"]
PROFILES = ["gaussian:v=0.01", "skin", "burley:d=0.02", "cubic:R=0.3"]
STRATEGIES = ["normal/mis/all", "mis-uniform/single/uniform-one", "mis-pbrt/mis/reservoir-4", "uniform-disk",
              "pbrt-v3", "cycles-2.8", "appleseed", "normal/single/all"]


def image_hash(result) -> str:
    """The first 16 hex digits of the SHA-256 of every array of a render (its tail of largest samples
    included) and its warnings."""
    h = hashlib.sha256()
    for a in (result.mean, result.var, result.cov, result.m3, result.batches, np.asarray(result.mask),
              result.tail, np.float64(result.max_sample_ratio)):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr(result.warnings).encode())
    return h.hexdigest()[:16]


def main() -> int:
    for scene_name in SCENES:
        scene = load_scene(scene_name).with_resolution((24, 24))
        for spec in PROFILES:
            profile = parse_profile(spec)
            for name in STRATEGIES:
                try:
                    r = render(scene, profile, Strategy.parse(name), 37, 3, threads=1)
                except Exception as exc:  # noqa: BLE001 - a combination the strategy refuses is a line too
                    print(scene_name, spec, name, type(exc).__name__)
                    continue
                print(scene_name, spec, name, image_hash(r), f"casts={r.probe_rays}+{r.extra['shadow_rays']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
