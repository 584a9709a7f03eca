"""Process CPU seconds of ten renders of the nightly's mix (64 x 64, one thread, after a 1-spp warm-up).

Same-session A/B of two commits: check the old one out in a worktree and alternate,

    for i in 1 2 3; do
        (cd ../old && PYTHONPATH=$PWD ../main/.venv/bin/python ../main/docs/measured/ab-renders.py old 1024)
        .venv/bin/python docs/measured/ab-renders.py new 1024
    done

and compare the minimum of each job's three times (docs/measured/ab-*.txt).
"""
import sys, time
from bssrdf_api.scene import load_scene
from reference.strategy import Strategy
from reference.profile import parse_profile
from impl_numpy.render import render
JOBS = [("plane", "gaussian:v=0.01", "normal/mis/all"), ("plane", "skin", "mis-pbrt/mis/all"),
        ("slab", "burley:d=0.02", "normal/single/uniform-one"), ("slab-thin", "skin", "mis-uniform/single/all"),
        ("slab-thick", "gaussian:v=0.01", "normal/mis/uniform-one"), ("corner", "cubic:R=0.3", "mis-pbrt/single/all"),
        ("sphere", "skin", "mis-pbrt/mis/reservoir-4"), ("sphere", "gaussian:v=0.01", "mis-uniform/mis/all"),
        ("plane", "cubic:R=0.3", "uniform-disk"), ("slab", "skin", "cycles-2.8")]
spp = int(sys.argv[2]) if len(sys.argv) > 2 else 256
total = 0.0
for sc, prof, st in JOBS:
    scene, profile, strategy = load_scene(sc), parse_profile(prof), Strategy.parse(st)
    render(scene, profile, strategy, 1, 0, threads=1)
    t = time.process_time()
    r = render(scene, profile, strategy, spp, 0, threads=1)
    dt = time.process_time() - t
    total += dt
    print(f"{sys.argv[1]} {sc:10s} {prof:16s} {st:28s} {dt:6.2f} s  ray {r.extra['ray_cpu_seconds']:5.2f}", flush=True)
print(f"{sys.argv[1]} total {total:.2f}")
