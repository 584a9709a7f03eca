"""Three measurements behind docs/cycles.md's scene and mapping choices, on real Cycles renders.

    python -m tools.cycles_checks mapping   # the node's Burley d: Radius Scale / 4 pi, or Cycles 2.8's albedo fit?
    python -m tools.cycles_checks filter    # where Blender's camera rays cross the pixel (Blackman-Harris 0.01)
    python -m tools.cycles_checks plane     # the grey plane's image mean against the samples per Cycles render

- mapping: the plane with its step moved to x = 0.5 (so the image mean depends on the profile's width),
  Color 0.2, 0.5, 0.8, Radius 1, 1024 spp; the p-value of the bias test (metrics.bias, batch means)
  against the exact image of d = Radius Scale / (4 pi) and of Cycles 2.8's d / s(A),
  s = 1.9 - A + 3.5 (A - 0.8)^2 (Christensen & Burley 2015 eq. 6);
- filter: a Lambertian plane whose shadow edge sits eps pixels from column 8's centre; the lit
  fraction of that column is the share of its camera rays right of the edge;
- plane: the grey plane (Radius 1), its image mean over the exact value at 64, 256 and 1024 samples
  per render (16 renders each), four seeds, with Blender's blue-noise sampler (the harness's) and
  with tabulated Sobol.
"""

from __future__ import annotations

import json
import math
import sys


import impl_cycles.render as cycles
from bssrdf_api.scene import load_scene, parse_scene
from metrics.bias import image_error, p_value
from reference.cycles_burley import truncated_mass
from reference.exact import exact_image
from reference.profile import parse_profile


def edited_scene(name="plane", edge_x=None, light=None, occluders=True):
    """The built-in scene `name` at 16 x 16 px, its occluders' edge at x = 0 moved to `edge_x`, the first
    light's direction `light`, or no occluders (also tests/test_cycles.py)."""
    data = json.loads(json.dumps(load_scene(name).with_resolution((16, 16)).canonical))
    if not occluders:
        data["occluders"] = []
    for occ in data.get("occluders", []):
        for corner in occ["corners"]:
            if edge_x is not None and corner[0] == 0.0:
                corner[0] = edge_x
    if light is not None:
        data["lights"][0]["direction"] = list(light)
    return parse_scene(data)


def mapping() -> None:
    scene = edited_scene(edge_x=0.5)
    print("| Color | d = Radius Scale / 4 pi: p | ratio | Cycles 2.8's albedo fit: p | ratio |")
    print("|---|---|---|---|---|")
    for a in (0.2, 0.5, 0.8):
        r = cycles.render(scene, parse_profile(f"cycles-burley:color={a},radius=1,scale=1"), None, 1024, 3, threads=1)
        cells = []
        for s in (1.0, 1.9 - a + 3.5 * (a - 0.8) ** 2):
            ref, mask = exact_image(scene, parse_profile(f"burley:d={1 / (4 * math.pi) / s}"))
            ref = ref * a / truncated_mass()
            err = image_error(r.mean, r.var, ref, mask, r.spp, batches=r.batches, cov=r.cov, m3=r.m3)
            cells.append(f"{p_value(err):.2g} | {r.mean[mask].mean() / ref[mask].mean():.4f}")
        print(f"| {a} | " + " | ".join(cells) + " |", flush=True)


def filter_offsets() -> None:
    print("| edge - centre (px) | lit share of column 8 |")
    print("|---|---|")
    for eps in (-0.008, -0.004, -0.002, 0.0, 0.002, 0.004, 0.008):
        r = cycles.render_material(edited_scene(edge_x=0.0625 + eps * 0.125), {"kind": "diffuse", "color": [1, 1, 1]},
                                   1.0, 256, 1, threads=1)
        print(f"| {eps:+.3f} | {r.mean[:, 8, 0].mean():.4f} |", flush=True)


def plane_per_render() -> None:
    scene, profile = edited_scene(), parse_profile("cycles-burley:color=0.8,radius=1,scale=1")
    ref, mask = exact_image(scene, profile)
    print("| sampler | samples per render | seed | image mean / exact - 1 | se |")
    print("|---|---|---|---|---|")
    for pattern in ("BLUE_NOISE", "TABULATED_SOBOL"):
        for per_render in (64, 256, 1024):
            for seed in (1, 2, 3, 4):
                r = cycles.render(scene, profile, None, 16 * per_render, seed, threads=1, sampling_pattern=pattern)
                err = image_error(r.mean, r.var, ref, mask, r.spp, batches=r.batches)
                print(f"| {pattern} | {per_render} | {seed} | {err.d[0] / err.ref_level[0]:+.5f} | "
                      f"{math.sqrt(err.cov[0, 0]) / err.ref_level[0]:.5f} |", flush=True)


if __name__ == "__main__":
    {"mapping": mapping, "filter": filter_offsets, "plane": plane_per_render}[sys.argv[1]]()
