"""`bssrdf-bench render`: an image of the scene's camera view, written as OpenEXR.

Channels R, G, B (per-pixel mean), var.R, var.G, var.B (variance of the mean)
and mask (1 where the camera sees the object); the header holds scene,
profile, strategy, spp, seed, implementation and version.
"""

from __future__ import annotations

import sys
from importlib.metadata import version

import impl_cycles.render as impl_cycles
from bssrdf_api.contract import render_checked
from bssrdf_api.cycles_random_walk import parse_random_walk
from bssrdf_api.registry import implementation
from bssrdf_bench.options import add_params, add_sampling, add_scene_profile, add_strategy, params_from, spp_from, strategy_from
from bssrdf_api.exr import write_exr
from reference.profile import parse_profile
from bssrdf_api.errors import InputError
from bssrdf_api.files import output_file
from bssrdf_api.scene import load_scene
from suites.jobs import OWN_SAMPLER

HELP = "render the scene's camera view with one implementation and strategy into an OpenEXR file"


def add_arguments(parser) -> None:
    add_scene_profile(parser)
    parser.add_argument("--impl", default="embree", help="embree | reference | point-cloud (with --strategy point-cloud) "
                                                         "| a plug-in (default: %(default)s)")
    add_strategy(parser)
    add_sampling(parser)
    parser.add_argument("--out", required=True, help="output .exr file (written atomically)")
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    parser.add_argument("--medium", default=None, metavar="cycles-random-walk:...",
                        help="with --impl cycles: render this Subsurface Scattering node (method RANDOM_WALK) "
                             "instead of a profile; the EXR holds Cycles' radiance, as ground-truth's does "
                             "(docs/cycles.md)")
    add_params(parser)


def metadata(scene, profile, strategy, spp, seed, impl) -> dict:
    """The header every rendered EXR carries (an implementation with its own sampler names that)."""
    return {"scene": scene.name, "scene_digest": scene.digest, "profile": profile.spec,
            "strategy": OWN_SAMPLER.get(impl, strategy.name),
            "spp": spp, "seed": seed, "impl": impl, "version": version("bssrdf-bench")}


def run(args) -> int:
    out = output_file(args.out)
    if out.suffix.lower() != ".exr":
        raise InputError("--out", f"must name an .exr file, got {args.out!r}")
    if args.threads is not None and args.threads < 1:
        raise InputError("--threads", f"must be >= 1, got {args.threads}")
    if args.medium is not None:
        return run_random_walk(args, out)
    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    strategy, spp = strategy_from(args), spp_from(args)
    impl = implementation(args.impl)
    params = params_from(args, args.impl, impl)
    result = render_checked(args.impl, impl, scene, profile, strategy, spp, args.seed,
                            threads=args.threads, progress=True, params=params)
    meta = {**metadata(scene, profile, strategy, result.spp, args.seed, args.impl), **result.metadata()}
    write_exr(out, result.channels(), meta)
    seen = int(result.mask.sum())
    print(f"{out}: {scene.name} {profile.name} {meta['strategy']} ({args.impl}, {result.spp} spp), "
          f"{seen} pixels seen, {result.seconds:.2f} s, {result.probe_rays} probe rays")
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def run_random_walk(args, out) -> int:
    """``--medium cycles-random-walk:...``: Cycles' own random walk of that node (impl_cycles.render)."""
    if args.impl != "cycles":
        raise InputError("--medium", f"renders Cycles' random walk: needs --impl cycles, got --impl {args.impl}")
    scene, node = load_scene(args.scene), parse_random_walk(args.medium)
    impl_cycles.require_cycles()
    result = impl_cycles.render_random_walk(scene, node, spp_from(args), args.seed, threads=args.threads)
    meta = {"scene": scene.name, "scene_digest": scene.digest, "medium": node.spec, "strategy": "cycles-random-walk",
            "spp": result.spp, "seed": args.seed, "impl": "cycles", "version": version("bssrdf-bench"),
            "pixel": "Cycles' radiance (the ground truth's unit)", **result.metadata()}
    write_exr(out, result.channels(), meta)
    print(f"{out}: {scene.name} {node.spec} (cycles RANDOM_WALK, {result.spp} spp), "
          f"{int(result.mask.sum())} pixels seen, {result.seconds:.2f} s")
    return 0
