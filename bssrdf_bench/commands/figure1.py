"""`bssrdf-bench figure1`: the talk's Figure 1 rendered by the fast path (`reports.figure1`).

Writes ``<out>/figure1.png`` (the four panels, their relative-variance maps and the two ratios),
``<out>/<letter>.exr`` per panel (the channels of `render`, for tev) and ``<out>/figure1.json``
(the ratios and each panel's job), the JSON last: a folder without it is an interrupted run.
"""

from __future__ import annotations

import json
from pathlib import Path

from bssrdf_api.contract import render_checked
from bssrdf_api.errors import InputError
from bssrdf_api.exr import write_exr
from bssrdf_api.files import write_text_atomic
from bssrdf_api.registry import implementation
from bssrdf_api.scene import load_scene
from bssrdf_bench.commands.render import metadata
from reference.profile import parse_profile
from reference.strategy import Strategy
from reports.figure1 import PANELS, RESOLUTION, SCENE, figure_png, ratios

HELP = "render the talk's Figure 1 (axis MIS at 25 spp, weight MIS at 16 spp) with the fast path"


def add_arguments(parser) -> None:
    parser.add_argument("--out", required=True, help="output folder (figure1.png, a.exr ... d.exr, figure1.json)")
    parser.add_argument("--scene", default=SCENE, help="built-in scene name or TOML scene file (default: %(default)s)")
    parser.add_argument("--size", type=int, default=RESOLUTION[0], help="width and height in pixels (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="the seed of every panel (default: %(default)s)")
    parser.add_argument("--impl", default="embree", help="implementation (default: %(default)s)")
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")


def run(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{args.out} is a file; give a folder")
    if not 8 <= args.size <= 4096:
        raise InputError("--size", f"must be 8 to 4096 pixels, got {args.size}")
    if args.seed < 0:
        raise InputError("--seed", f"must be >= 0, got {args.seed}")
    scene = load_scene(args.scene).with_resolution((args.size, args.size))
    impl = implementation(args.impl)
    (out / "figure1.json").unlink(missing_ok=True)
    images, spp, jobs = {}, {}, {}
    for p in PANELS:
        profile, strategy = parse_profile(p.profile), Strategy.parse(p.strategy)
        result = render_checked(args.impl, impl, scene, profile, strategy, p.spp, args.seed, threads=args.threads)
        meta = metadata(scene, profile, strategy, p.spp, args.seed, args.impl)
        write_exr(out / f"{p.letter}.exr", result.channels(), {**meta, **result.metadata()})
        images[p.letter], spp[p.letter] = result, p.spp
        jobs[p.letter] = {**meta, "caption": p.caption, "seconds": result.seconds}
        print(f"({p.letter}) {p.caption}: {p.strategy}, {p.spp} spp, {result.seconds:.1f} s")
    measured = ratios(images, spp)
    title = f"{scene.name}, {args.size}×{args.size}, seed {args.seed}, {args.impl}"
    png = figure_png(images, spp, measured, title)
    (out / "figure1.png").write_bytes(png)
    doc = {"scene": scene.name, "resolution": [args.size, args.size], "seed": args.seed,
           "ratios": [r.as_json() for r in measured], "panels": jobs}
    write_text_atomic(out / "figure1.json", json.dumps(doc, indent=2) + "\n")
    for r in measured:
        print(r.text())
    print(f"wrote {out}/figure1.png, {out}/a.exr ... d.exr and {out}/figure1.json")
    return 0
