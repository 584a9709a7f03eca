"""The point cloud's error against the exact value, separated (docs/point-clouds.md).

    python -m tools.pointcloud_error discretisation [--resolution 16] [--seeds 4]
    python -m tools.pointcloud_error hierarchy [--resolution 16]
    python -m tools.pointcloud_error step [--resolution 16] [--seeds 4]
    python -m tools.pointcloud_error mesh [--resolution 32] [--seeds 4] [--spp 65536]

``discretisation``: the exact sum's relative RMS error over the image (against the exact
image, SPEC §4) as the spacing s falls, per scene, at s/√v = 1.6 ... 0.1 for one Gaussian
(v = 0.01 mm²; the plane also at 1e-4), the RMS over seeds, the slope of log error
against log s (Theil-Sen) and the stratified prediction (s²/v)/sqrt(48π) of a uniformly lit
plane. ``hierarchy``: the octree's extra error over the exact sum of the same point set
against ε: its relative RMS and largest pixel error (÷ ε), the nodes that stood for
their points and the evaluation's CPU seconds against the exact sum's. ``step``: the exact
sum's error within Rm of the shadow step at x = 0 against the rest of the image (plane, slabs).
``mesh``: the exact sum on the crease and the bumpy ball against the fast path's converged image
(mis-uniform/mis/all at ``--spp``, no exact value for a mesh): the relative RMS error less the
converged image's own noise in quadrature (RMS over seeds), and the image mean's relative error.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy import stats

from bssrdf_api.scene import load_scene, parse_scene
from impl_pointcloud.exact_sum import exact_sum, kd_tree
from impl_pointcloud.hierarchy import hierarchical_sum
from impl_pointcloud.octree import build_octree
from impl_pointcloud.points import distribute
from impl_pointcloud.surface import surface_pieces
from reference.exact import exact_image
from reference.profile import parse_profile
from reference.render import primary_hits

RATIOS = (1.6, 0.8, 0.4, 0.2, 0.1)
EPSILONS = (0.01, 0.05, 0.2, 0.5, 1.0)
CASES = (("plane-uniform", 0.01), ("plane-uniform", 1e-4), ("plane", 0.01), ("plane", 1e-4), ("sphere", 0.01),
         ("corner", 0.01), ("slab-thin", 0.01), ("slab", 0.01))


def scene_of(name: str, resolution: int):
    """A built-in scene at `resolution`², or ``plane-uniform``: the plane without its occluder."""
    if name == "plane-uniform":
        data = json.loads(json.dumps(load_scene("plane").canonical))
        data.pop("occluders", None)
        data["camera"]["resolution"] = [resolution, resolution]
        return parse_scene(data)
    return load_scene(name).with_resolution((resolution, resolution))


def relative_rms(img: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(((img - ref) ** 2).sum() / (ref ** 2).sum()))


def setup(scene, profile, spacing, seed):
    pts = distribute(scene, surface_pieces(scene, profile.rm_max), spacing, seed)
    shading, _, mask = primary_hits(scene)
    ref, ref_mask = exact_image(scene, profile)
    return pts, shading[mask], ref[mask], len(pts)


def discretisation(resolution: int, seeds: int) -> None:
    print(f"# exact sum: relative RMS error over the image ({resolution}x{resolution}), RMS over {seeds} seeds")
    print("scene          v       " + "".join(f"  s/√v={r:<5g}" for r in RATIOS) + "  slope  points at 0.1")
    for name, v in CASES:
        scene, profile = scene_of(name, resolution), parse_profile(f"gaussian:v={v:g}")
        errs, count = [], 0
        for ratio in RATIOS:
            e = []
            for seed in range(seeds):
                pts, shading, ref, count = setup(scene, profile, ratio * np.sqrt(v), seed)
                e.append(relative_rms(exact_sum(pts, kd_tree(pts), profile, shading), ref))
            errs.append(float(np.sqrt(np.mean(np.square(e)))))
        slope = stats.theilslopes(np.log(errs), np.log(RATIOS))[0]
        print(f"{name:<14} {v:<7g}" + "".join(f"  {x:<10.3g}" for x in errs) + f"  {slope:5.2f}  {count:,}")
    print(f"{'prediction':<14} {'uniform':<7}" + "".join(f"  {r**2 / np.sqrt(48 * np.pi):<10.3g}" for r in RATIOS)
          + "   2.00")


def step(resolution: int, seeds: int) -> None:
    """The shadow step at x = 0: the exact sum's error within Rm of it against the rest of the image."""
    print(f"# exact sum near the shadow step (|x| < Rm) and away from it ({resolution}x{resolution}, {seeds} seeds)")
    print("scene          v       band   " + "".join(f"  s/√v={r:<5g}" for r in RATIOS) + "  slope")
    for name, v in (("plane", 0.01), ("slab-thin", 0.01), ("slab", 0.01)):
        scene, profile = scene_of(name, resolution), parse_profile(f"gaussian:v={v:g}")
        shading, _, mask = primary_hits(scene)
        near = np.abs(shading[mask][:, 0]) < profile.rm_max
        rows = {True: [], False: []}
        for ratio in RATIOS:
            e = {True: [], False: []}
            for seed in range(seeds):
                pts, sh, ref, _ = setup(scene, profile, ratio * np.sqrt(v), seed)
                img = exact_sum(pts, kd_tree(pts), profile, sh)
                for band in (True, False):
                    sel = near if band else ~near
                    e[band].append(relative_rms(img[sel], ref[sel]) if sel.any() and (ref[sel] > 0).any() else np.nan)
            for band in (True, False):
                rows[band].append(float(np.sqrt(np.mean(np.square(e[band])))))
        for band in (True, False):
            slope = stats.theilslopes(np.log(rows[band]), np.log(RATIOS))[0]
            print(f"{name:<14} {v:<7g} {'step' if band else 'away':<6}" + "".join(f"  {x:<10.3g}" for x in rows[band])
                  + f"  {slope:5.2f}")


def hierarchy(resolution: int) -> None:
    print(f"# octree against the exact sum of the same points, s/√v = 0.2, v = 0.01 ({resolution}x{resolution})")
    print("scene          eps    rel RMS    max/eps   nodes/pixel  CPU s (exact)")
    v = 0.01
    for name in ("plane-uniform", "plane", "sphere", "corner", "slab-thin"):
        scene, profile = scene_of(name, resolution), parse_profile(f"gaussian:v={v:g}")
        pts, shading, ref, _ = setup(scene, profile, 0.2 * np.sqrt(v), 0)
        t = time.process_time()
        exact = exact_sum(pts, kd_tree(pts), profile, shading)
        t_exact = time.process_time() - t
        tree = build_octree(pts)
        lit = exact > 1e-3 * exact.max()
        for eps in EPSILONS:
            t = time.process_time()
            hier, nodes = hierarchical_sum(pts, tree, profile, shading, eps)
            t_h = time.process_time() - t
            rel = np.abs(hier - exact)[lit] / exact[lit]
            print(f"{name:<14} {eps:<6g} {relative_rms(hier, exact):<10.3g} {rel.max() / eps:<9.3f} "
                  f"{nodes / len(shading):<12.0f} {t_h:.3f} ({t_exact:.3f})")


def mesh(resolution: int, seeds: int, spp: int) -> None:
    """The point cloud on meshes against the fast path's converged image (the discretisation error alone)."""
    from impl_numpy.render import render as fast_render
    from impl_pointcloud.render import render as pc_render
    from reference.strategy import Strategy

    v = 0.01
    print(f"# exact sum on meshes against mis-uniform/mis/all at {spp} spp ({resolution}x{resolution}, v = {v}): "
          f"relative RMS error less the reference's noise, RMS over {seeds} seeds; mean: the image mean's "
          "relative error, largest over the seeds")
    print("scene     ref noise " + "".join(f"  s/√v={r:<5g}" for r in RATIOS) + "  slope  points at 0.1  mean at 0.1")
    for name in ("crease", "bumpy"):
        scene, profile = load_scene(name).with_resolution((resolution, resolution)), parse_profile(f"gaussian:v={v:g}")
        ref = fast_render(scene, profile, Strategy.parse("mis-uniform/mis/all"), spp, 0)
        m = ref.mask
        level = (ref.mean[m] ** 2).sum()
        noise2 = ref.var[m].sum() / level
        errs, count, means = [], 0, []
        for ratio in RATIOS:
            e2 = []
            for seed in range(seeds):
                r = pc_render(scene, profile, Strategy.parse("point-cloud"), 1, seed, spacing=ratio * np.sqrt(v))
                d = (r.mean - ref.mean)[m]
                e2.append((d**2).sum() / level - noise2)
                count, mean = r.extra["point_count"], d.sum() / ref.mean[m].sum()
                if ratio == RATIOS[-1]:
                    means.append(abs(mean))
            errs.append(float(np.sqrt(max(np.mean(e2), 0.0))))
        pos = np.array(errs) > 0
        slope = stats.theilslopes(np.log(np.array(errs)[pos]), np.log(np.array(RATIOS)[pos]))[0]
        print(f"{name:<9} {np.sqrt(noise2):<9.3g}" + "".join(f"  {x:<10.3g}" for x in errs)
              + f"  {slope:5.2f}  {count:<13,}  {max(means):.2g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("discretisation", "hierarchy", "step", "mesh"))
    parser.add_argument("--resolution", type=int, default=None, help="16; 32 for mesh")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--spp", type=int, default=65536, help="the converged image's spp (mesh)")
    args = parser.parse_args()
    if args.what == "mesh":
        mesh(args.resolution or 32, args.seeds, args.spp)
        return
    args.resolution = args.resolution or 16
    if args.what == "hierarchy":
        hierarchy(args.resolution)
    else:
        (discretisation if args.what == "discretisation" else step)(args.resolution, args.seeds)


if __name__ == "__main__":
    main()
