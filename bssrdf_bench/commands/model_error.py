"""`bssrdf-bench model-error`: how far a fitted BSSRDF departs from the medium it was fitted to.

For every scene: the fitted profile rendered by the fast implementation
(divided by pi: SPEC §1 compares L/pi with the volpath radiance) against the
Mitsuba volpath ground truth of the medium. Per scene it writes
``<out>/<scene>/{ground_truth,bssrdf,error}.exr`` and one ``summary.json``.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from bssrdf_bench.commands.ground_truth import add_ground_truth_options, cache_dir_from
from impl_mitsuba.fit import fit_medium, profile_toml
from impl_mitsuba.ground_truth import render_ground_truth
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.strip import marginal
from bssrdf_api.exr import write_exr
from reference.profile import parse_profile
from bssrdf_api.results import RenderResult
from reference.strategy import Strategy
from metrics.job import RELMSE_EPSILON, relmse, ssim
from bssrdf_api.errors import InputError
from bssrdf_api.files import write_text_atomic
from bssrdf_bench.options import existing_parent
from bssrdf_api.scene import BUILTIN_SCENES, load_scene

HELP = "compare a profile fitted to a medium (fast implementation) with the medium's volpath ground truth"


def add_arguments(parser) -> None:
    parser.add_argument("--medium", required=True, help="sigma_t=S[:S:S],albedo=A[:A:A][,g=G] (1/mm) or a TOML file")
    parser.add_argument("--out", required=True, help="output directory (EXRs and summary.json)")
    parser.add_argument("--spp", type=int, default=1024, help="ground-truth samples per pixel (default: %(default)s)")
    parser.add_argument("--bssrdf-spp", type=int, default=1024,
                        help="fast-implementation samples per pixel (default: %(default)s)")
    parser.add_argument("--profile", default=None,
                        help="profile to compare (default: fit one as fit-profile does, saved as OUT/profile.toml)")
    parser.add_argument("--fit-spp", type=int, default=4096, help="samples per pixel of the fit (default: %(default)s)")
    parser.add_argument("--strategy", default="mis-uniform/mis/all", help="BSSRDF strategy (default: %(default)s)")
    parser.add_argument("--scenes", default=",".join(BUILTIN_SCENES), help="comma-separated (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    add_ground_truth_options(parser)


def fitted_profile(medium, spp, seed, cache_dir, out: Path, roulette="auto"):
    """Fit the medium's profile (as `fit-profile` does) and save it as out/profile.toml."""
    fit, _, _ = fit_medium(medium, spp, seed, cache_dir, roulette=roulette, progress=True)
    path = out / "profile.toml"
    write_text_atomic(path, profile_toml(fit, f"fit:{medium.spec}", [f"fitted to {medium.spec} at {spp} spp",
                                                                      f"chi2/dof {fit.chi2_per_dof.tolist()}"]))
    return parse_profile(path), {"path": str(path), "chi2_per_dof": fit.chi2_per_dof.tolist()}


def signed_relative_error(img, ref, mask, epsilon=RELMSE_EPSILON):
    """(img - ref) / sqrt(ref^2 + epsilon) on the mask, 0 elsewhere: its mean square is relMSE."""
    return np.where(mask[..., None], (img - ref) / np.sqrt(ref * ref + epsilon), 0.0)


BLOCK = 8  # pixels per side of the blocks of `block_chi2`


def block_chi2(img, var_img, ref, var_ref, mask, block=BLOCK, ref_rows_shared=1) -> float:
    """Mean z^2 of the differences of block x block pixel means (blocks wholly in the mask).

    Per-pixel Monte Carlo estimates far from the light are skewed (rare large
    samples: a pixel's mean and its sample variance rise together), which
    inflates the per-pixel mean z^2 even without bias; block means are close to
    Gaussian, so this is about 1 when the two images agree within their noise.
    `var_ref` is the reference's true per-pixel variance; where
    `ref_rows_shared` rows repeat the same samples (a strip: `impl_mitsuba.strip`),
    the ``min(block, ref_rows_shared)`` rows of a block column that share them
    multiply its block-mean variance by that many.
    """
    h, w = (mask.shape[0] // block) * block, (mask.shape[1] // block) * block

    def blocks(a):
        return a[:h, :w].reshape(h // block, block, w // block, block, *a.shape[2:])

    full = blocks(mask).all(axis=(1, 3))
    if not full.any():
        return math.nan
    diff = blocks(img - ref).mean(axis=(1, 3))
    var = (blocks(var_img).sum(axis=(1, 3)) + min(block, ref_rows_shared) * blocks(var_ref).sum(axis=(1, 3))) / block**4
    used = full[..., None] & (var > 0)
    return float((diff[used] ** 2 / var[used]).mean()) if used.any() else math.nan


def compare(bssrdf: RenderResult, gt: RenderResult) -> tuple[dict, np.ndarray, np.ndarray]:
    """Metrics of the BSSRDF image L/pi against the ground truth, and the error maps (signed relative, z).

    A ground truth rendered as one repeated row (`impl_mitsuba.strip`) enters
    with its row's true per-pixel variance; the block chi^2 counts the rows
    that share its samples (`block_chi2`).
    """
    img, var = bssrdf.mean / math.pi, bssrdf.var / math.pi**2
    _, _, shared = marginal(gt)
    gt_var = gt.var / shared
    mask = gt.mask & bssrdf.mask
    rel = signed_relative_error(img, gt.mean, mask)
    total = var + gt_var
    z = np.where(mask[..., None] & (total > 0), (img - gt.mean) / np.sqrt(np.where(total > 0, total, 1.0)), 0.0)
    used = mask[..., None] & (total > 0)
    worst = np.unravel_index(np.argmax(np.abs(rel).max(axis=-1)), mask.shape)
    metrics = {
        "relmse": relmse(img, gt.mean, mask), "ssim": ssim(img, gt.mean, mask),
        "mean_signed_relative_error": float(rel[mask].mean()) if mask.any() else math.nan,
        "max_abs_relative_error": float(np.abs(rel[worst]).max()),
        "max_error_pixel": [int(worst[0]), int(worst[1])],
        "chi2_per_pixel": float((z[used] ** 2).mean()) if used.any() else math.nan,
        "chi2_per_block": block_chi2(img, var, gt.mean, gt_var, mask, ref_rows_shared=shared),
        "fraction_beyond_3_sigma": float((np.abs(z[used]) > 3).mean()) if used.any() else math.nan,
        "gt_relative_stderr_median": float(np.median(np.sqrt(gt_var[mask]) / np.maximum(gt.mean[mask], 1e-12)))
        if mask.any() else math.nan,
        "gt_rows_sharing_samples": shared,
    }
    return metrics, rel, z


def run(args) -> int:
    logging.basicConfig(level=logging.WARNING)
    from impl_numpy.render import render as render_bssrdf
    medium = parse_medium(args.medium)
    strategy = Strategy.parse(args.strategy)
    scenes = [load_scene(name.strip()) for name in args.scenes.split(",") if name.strip()]
    if not scenes:
        raise InputError("--scenes", "names no scene")
    names = [scene.name for scene in scenes]
    if len(set(names)) != len(names):
        raise InputError("--scenes", f"two scenes share a name (their folders would collide): {names}")
    out = existing_parent("--out", args.out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{args.out} is a file; give a folder")
    # summary.json is written last: a folder without one is an interrupted run, never a stale mix.
    (out / "summary.json").unlink(missing_ok=True)
    cache_dir = cache_dir_from(args)
    if args.profile:
        profile, fit_info = parse_profile(args.profile), {"path": args.profile}
    else:
        profile, fit_info = fitted_profile(medium, args.fit_spp, args.seed, cache_dir, out, args.roulette)
    summary = {"medium": medium.spec, "profile": profile.spec, "fit": fit_info, "strategy": strategy.name,
               "spp": args.spp, "bssrdf_spp": args.bssrdf_spp, "epsilon": RELMSE_EPSILON,
               "error_map": "(bssrdf/pi - gt) / sqrt(gt^2 + epsilon)", "scenes": {}}
    print(f"model error of {profile.name} against {medium.spec} ({strategy.name}, "
          f"{args.bssrdf_spp} spp BSSRDF, {args.spp} spp volpath)")
    print(f"  {'scene':<11} {'relMSE':>9} {'SSIM':>6} {'mean rel':>9} {'max |rel|':>9} {'chi2/px':>8} "
          f"{'chi2/blk':>8}")
    for scene in scenes:
        gt = render_ground_truth(scene, medium, args.spp, args.seed, progress=True, cache_dir=cache_dir,
                                 roulette=args.roulette)
        bssrdf = render_bssrdf(scene, profile, strategy, args.bssrdf_spp, args.seed, progress=True)
        metrics, rel, z = compare(bssrdf, gt)
        metrics.update({"gt_seconds": gt.seconds, "bssrdf_seconds": bssrdf.seconds, "variant": gt.extra.get("variant"),
                        "gt_cache": gt.extra.get("cache"), "warnings": list(gt.warnings) + list(bssrdf.warnings)})
        summary["scenes"][scene.name] = metrics
        meta = {"scene": scene.name, "scene_digest": scene.digest, "medium": medium.spec, "profile": profile.spec}
        write_exr(out / scene.name / "ground_truth.exr", gt.channels(), {**meta, **gt.extra})
        scaled = RenderResult(bssrdf.mean / math.pi, bssrdf.var / math.pi**2, bssrdf.mask, bssrdf.spp,
                              bssrdf.seconds, bssrdf.probe_rays)
        write_exr(out / scene.name / "bssrdf.exr", scaled.channels(),
                  {**meta, "strategy": strategy.name, "spp": bssrdf.spp, "pixel": "L/pi"})
        error = {**{c: rel[..., i].astype(np.float32) for i, c in enumerate("RGB")},
                 **{f"z.{c}": z[..., i].astype(np.float32) for i, c in enumerate("RGB")},
                 "mask": (gt.mask & bssrdf.mask).astype(np.float32)}
        write_exr(out / scene.name / "error.exr", error, {**meta, "error_map": summary["error_map"]})
        print(f"  {scene.name:<11} {metrics['relmse']:9.3g} {metrics['ssim']:6.3f} "
              f"{metrics['mean_signed_relative_error']:+9.3f} {metrics['max_abs_relative_error']:9.3f} "
              f"{metrics['chi2_per_pixel']:8.3g} {metrics['chi2_per_block']:8.3g}")
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
    print(f"wrote {out}/summary.json and {len(scenes)} x 3 EXRs")
    return 0
