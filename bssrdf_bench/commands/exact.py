"""`bssrdf-bench exact`: the exact L_c(P) by quadrature (SPEC §4)."""

from __future__ import annotations

import json

from bssrdf_bench.options import add_scene_profile, point_from
from reference.profile import parse_profile
from reference.surface import surface_normal
from bssrdf_api.scene import load_scene

HELP = "exact L(P) at a surface point, by quadrature (relative error <= 1e-9)"


def add_arguments(parser) -> None:
    add_scene_profile(parser)
    parser.add_argument("--at", required=True, help="shading point X,Y,Z on the object's surface (mm)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from reference.exact import exact_value

    scene, profile, point = load_scene(args.scene), parse_profile(args.profile), point_from(args.at)
    surface_normal(scene.object, point)
    value = exact_value(scene, profile, point)
    if args.json:
        print(json.dumps({"value": [float(v) for v in value]}))
    else:
        print(f"{scene.name} {profile.name} at {point.tolist()}: " + "  ".join(
            f"{name}={v:.12g}" for name, v in zip("RGB", value)))
    return 0
