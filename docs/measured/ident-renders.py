"""A hash of every array of 192 renders (6 scenes x 4 profiles x 8 strategies, peers included; 24 x 24,
37 spp: a batch of 32 and one of 5) and their probe + Embree shadow-ray counts, one line each.

Bit-identity of two commits: run it in each tree and compare the hash columns,

    (cd ../old && PYTHONPATH=$PWD ../main/.venv/bin/python ../main/docs/measured/ident-renders.py) > old.txt
    .venv/bin/python docs/measured/ident-renders.py > new.txt

appleseed's 12 lines with cubic and Burley lobes are its InputError (it models Gaussian lobes only).
"""
import hashlib, sys
import numpy as np
from bssrdf_api.scene import load_scene
from reference.strategy import Strategy
from reference.profile import parse_profile
from impl_numpy.render import render
out = {}
strategies = ["normal/mis/all", "mis-uniform/single/uniform-one", "mis-pbrt/mis/reservoir-4", "uniform-disk",
              "pbrt-v3", "cycles-2.8", "appleseed", "normal/single/all"]
for scene_name in ["plane", "sphere", "corner", "slab", "slab-thin", "slab-thick"]:
    scene = load_scene(scene_name).with_resolution((24, 24))
    for prof in ["gaussian:v=0.01", "skin", "burley:d=0.02", "cubic:R=0.3"]:
        profile = parse_profile(prof)
        for st in strategies:
            try:
                r = render(scene, profile, Strategy.parse(st), 37, 3, threads=1)
            except Exception as e:
                out[(scene_name, prof, st)] = type(e).__name__
                continue
            h = hashlib.sha256()
            for a in (r.mean, r.var, r.cov, r.m3, r.batches, np.asarray(r.mask)):
                h.update(np.ascontiguousarray(a).tobytes())
            h.update(repr(r.warnings).encode())
            out[(scene_name, prof, st)] = h.hexdigest()[:16] + f" casts={r.probe_rays}+{r.extra.get('shadow_rays')}"
for k, v in out.items():
    print(*k, v)
