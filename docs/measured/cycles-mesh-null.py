"""The Cycles-on-a-mesh test's rule (|d| < 4 se per channel) on seeds of the null (the model agrees)."""
import numpy as np
from bssrdf_api.scene import load_scene
from impl_cycles import render as cycles
from impl_numpy.render import render as fast_render
from reference.profile import parse_profile
from reference.strategy import Strategy

scene = load_scene("crease").with_resolution((16, 16))
spec = "cycles-burley:color=0.8,radius=1,scale=0.1"
zs, fails = [], 0
for seed in range(16):
    a = cycles.render(scene, parse_profile(spec), None, 256, 100 + seed, threads=2)
    b = fast_render(scene, parse_profile(spec), Strategy.parse("cycles-5.0"), 512, 100 + seed, threads=2)
    mask = a.mask & b.mask
    means = [r.batches[mask].mean(axis=0) for r in (a, b)]
    d = means[0].mean(axis=0) - means[1].mean(axis=0)
    se = np.sqrt(sum(m.var(axis=0, ddof=1) / len(m) for m in means))
    z = d / se
    zs.append(z); fails += int(np.any(np.abs(z) >= 4))
zs = np.array(zs)
print(f"16 seeds x 3 channels: z mean {zs.mean():+.2f}, sd {zs.std(ddof=1):.2f}, max |z| {np.abs(zs).max():.2f}, "
      f"seeds failing the rule {fails}/16")
