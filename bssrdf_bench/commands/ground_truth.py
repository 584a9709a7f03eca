"""`bssrdf-bench ground-truth`: the Mitsuba volpath ground truth of a scene filled with a medium."""

from __future__ import annotations

import logging

import numpy as np

from impl_mitsuba.cache import default_cache_dir
from bssrdf_api.errors import InputError
from impl_mitsuba.ground_truth import STRIP_MODES, render_ground_truth
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.scene_dict import ROULETTE_MODES
from impl_mitsuba.strip import marginal
from bssrdf_api.exr import write_exr
from bssrdf_api.files import output_file
from bssrdf_api.scene import load_scene

HELP = "render the Mitsuba 3 volpath ground truth of a scene filled with a medium (EXR)"


def add_arguments(parser) -> None:
    parser.add_argument("--scene", required=True, help="built-in scene name or TOML scene file")
    parser.add_argument("--medium", required=True,
                        help="sigma_t=S[:S:S],albedo=A[:A:A][,g=G][,boundary=null|cycles:IOR:ROUGHNESS] (1/mm), "
                             "cycles-random-walk:color=..,radius=..,scale=.. (docs/cycles.md), or a medium TOML file")
    parser.add_argument("--spp", type=int, default=None,
                        help="samples per pixel (>= 2); with --target-stderr the most it may take")
    parser.add_argument("--target-stderr", type=float, default=None, metavar="REL",
                        help="render passes until the median relative standard error per pixel is at most REL")
    parser.add_argument("--max-seconds", type=float, default=None, metavar="S",
                        help="with --target-stderr: stop after the pass that passes S seconds (not cached then)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    parser.add_argument("--out", required=True, help="output EXR (R, G, B, var.R, var.G, var.B, mask)")
    parser.add_argument("--max-depth", type=int, default=-1,
                        help="volpath max_depth: -1 unbounded (default), 2 single scattering")
    parser.add_argument("--strip", default="auto", choices=STRIP_MODES,
                        help="auto: a scene that does not change along the rows (the plane) is one row, "
                             "repeated; off: every pixel (default: %(default)s)")
    add_ground_truth_options(parser)


def add_ground_truth_options(parser) -> None:
    """The ground truth's cache and Russian roulette: shared by ground-truth, fit-profile, model-error."""
    parser.add_argument("--cache-dir", default=None,
                        help=f"ground-truth cache (default: $BSSRDF_BENCH_CACHE_DIR or {default_cache_dir()})")
    parser.add_argument("--no-cache", action="store_true", help="render even if cached, and do not cache")
    parser.add_argument("--roulette", default="auto", choices=ROULETTE_MODES,
                        help="Russian roulette: auto (off above albedo 0.975, where Mitsuba's has infinite "
                             "variance), mitsuba (always, fast, fireflies), off (default: %(default)s)")


def cache_dir_from(args):
    if args.no_cache:
        return None
    return args.cache_dir or "default"


def run(args) -> int:
    logging.basicConfig(level=logging.WARNING)
    if args.spp is None and args.target_stderr is None:
        raise InputError("--spp", "give --spp N or --target-stderr REL")
    output_file(args.out)  # refuse a bad path before rendering
    scene, medium = load_scene(args.scene), parse_medium(args.medium)
    result = render_ground_truth(scene, medium, args.spp, args.seed, progress=True, cache_dir=cache_dir_from(args),
                                 max_depth=args.max_depth, roulette=args.roulette, strip=args.strip,
                                 target_stderr=args.target_stderr, max_seconds=args.max_seconds)
    meta = {k: v for k, v in result.extra.items() if k != "cache"}
    write_exr(args.out, result.channels(), meta)
    w, h = scene.camera.resolution
    print(f"wrote {args.out}: {scene.name}, {medium.spec}, {w}x{h} at {result.spp} spp, "
          f"variant {meta['variant']}, rr_depth {meta['rr_depth']}, {meta['seconds']:.1f} s render "
          f"(cache {result.extra['cache']})")
    print(f"  variant: {meta['variant_reason']}")
    if "strip" in meta:
        print(f"  one row rendered (row {meta['strip']['row']}) and repeated over {h}: the scene does not change "
              f"along the rows; var channels hold {h} x its variance (impl_mitsuba/strip.py)")
    mean, var, _ = marginal(result)
    seen = result.mask[meta["strip"]["row"]][None] if "strip" in meta else result.mask
    if seen.any():
        rel = np.sqrt(var[seen]) / np.maximum(np.abs(mean[seen]), 1e-12)
        print(f"  mean radiance {result.mean[result.mask].mean():.6g}, median relative stderr "
              f"{np.median(rel.max(axis=-1)):.3g}")
    for warning in result.warnings:
        print(f"  warning: {warning}")
    return 0
