"""`bssrdf-bench export`: a scene and a `cycles-burley` profile as a .blend file (docs/cycles.md)."""

from __future__ import annotations

from bssrdf_api.errors import InputError
from bssrdf_api.files import output_file
from bssrdf_api.scene import load_scene
from bssrdf_bench.options import add_scene_profile
from reference.profile import parse_profile

HELP = "write a scene with a cycles-burley profile as a .blend file that Blender renders with Cycles"


def add_arguments(parser) -> None:
    add_scene_profile(parser)
    parser.add_argument("--out", required=True, help="the .blend file to write")
    parser.add_argument("--spp", type=int, default=1024, help="Cycles samples stored in the file (default 1024)")


def run(args) -> int:
    from impl_cycles.render import export_blend

    if not str(args.out).endswith(".blend"):
        raise InputError("--out", f"must end in .blend, got {args.out!r}")
    if args.spp < 1:
        raise InputError("--spp", f"must be an integer >= 1, got {args.spp!r}")
    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    output_file(args.out)
    export_blend(scene, profile, args.out, args.spp)
    print(f"{args.out}: {scene.name} with {profile.name} ({args.spp} samples; Cycles' pixel is L/pi)")
    return 0
