"""`bssrdf-bench estimate`: a Monte Carlo estimate of L_c(P) at one surface point."""

from __future__ import annotations

import json

from bssrdf_api.errors import InputError
from bssrdf_api.registry import implementation
from bssrdf_bench.options import (add_params, add_sampling, add_scene_profile, add_strategy, params_from, point_from,
                                  spp_from, strategy_from)
from reference.profile import parse_profile
from bssrdf_api.scene import load_scene

HELP = "estimate L(P) at a surface point with one implementation and strategy"


def add_arguments(parser) -> None:
    add_scene_profile(parser)
    parser.add_argument("--at", required=True, help="shading point X,Y,Z on the object's surface (mm)")
    parser.add_argument("--impl", default="reference", help="reference | embree | cycles | point-cloud (with "
                                                            "--strategy point-cloud) | a plug-in (default: %(default)s)")
    add_strategy(parser)
    add_sampling(parser)
    add_params(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    strategy, point, spp = strategy_from(args), point_from(args.at), spp_from(args)
    impl = implementation(args.impl)
    if not callable(getattr(impl, "estimate_point", None)):
        raise InputError("--impl", f"implementation {args.impl!r} renders images only (no estimate_point); "
                                   "use `render`, or `points` and `score`")
    estimate = impl.estimate_point(scene, profile, strategy, point, spp, args.seed, **params_from(args, args.impl, impl))
    if args.json:
        print(json.dumps(estimate.as_json()))
    else:
        print(f"{scene.name} {profile.name} {strategy.name} at {point.tolist()} ({args.impl}, {spp} spp)")
        for c, name in enumerate("RGB"):
            print(f"  {name}: {estimate.value[c]:.9g} ± {estimate.stderr[c]:.3g}")
        print(f"  {estimate.seconds:.3f} s, {estimate.probe_rays} probe rays")
        for w in estimate.warnings:
            print(f"  warning: {w}")
    return 0
