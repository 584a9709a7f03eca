"""`bssrdf-bench bench`: speed of the fast path on one scene (issues 3 and 15).

Prints probe-ray throughput (embreex and Mitsuba LLVM on the same mesh and
rays), samples per second and CPU time per sample outside Embree per
strategy, the ray-casting share of the time and the rate the rays alone
would allow, weight MIS / single lobe on skin, and the speedup over the
reference.
"""

from __future__ import annotations

import json
import os

from bssrdf_bench.options import add_scene_profile
from reference.profile import parse_profile
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene

HELP = "measure probe-ray throughput, samples/s and CPU time outside Embree per strategy, and the ray share"


def add_arguments(parser) -> None:
    add_scene_profile(parser)
    parser.add_argument("--spp", type=int, default=256,
                        help="samples per pixel of the timed renders (default: %(default)s)")
    parser.add_argument("--probe-spp", type=int, default=64,
                        help="probe segments per pixel for the ray-throughput figures (default: %(default)s)")
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    parser.add_argument("--no-mitsuba", action="store_true", help="skip the Mitsuba comparison")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _print(out: dict) -> None:
    mitsuba = out["mitsuba_mrays_per_s"]
    print(f"probe rays, embreex multi-hit: {out['probe_mrays_per_s']:.2f} Mrays/s")
    if mitsuba is None:
        print(f"probe rays, Mitsuba LLVM:      unavailable ({out['mitsuba_unavailable']})")
    else:
        print(f"probe rays, Mitsuba LLVM:      {mitsuba:.2f} Mrays/s "
              f"(embreex / Mitsuba, interleaved runs: {out['probe_speedup_vs_mitsuba']:.2f})")
    print(f"ray casting share of the time: {out['ray_time_share']:.1%}")
    print(f"rays alone would allow:        {out['ray_only_bound_samples_per_s'] / 1e6:.3f} M samples/s")
    print(f"weight MIS / single (skin):    {out['weight_mis_time_ratio']:.3f}")
    if out["speedup_vs_reference"] is not None:  # the reference does not render meshes
        print(f"speedup over the reference:    {out['speedup_vs_reference']:.1f}x")
    print(f"{'strategy':32s} {'samples/s':>10s} {'us/sample outside Embree':>25s}")
    for name, rate in out["samples_per_s"].items():
        print(f"  {name:30s} {rate / 1e6:8.3f} M {out['outside_embree_us_per_sample'][name]:25.3f}")


def run(args) -> int:
    for name in ("spp", "probe_spp"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')}", f"must be >= 1, got {getattr(args, name)}")
    if args.threads is not None and args.threads < 1:
        raise InputError("--threads", f"must be >= 1, got {args.threads}")
    from bssrdf_bench.mitsuba_rays import mitsuba_figures  # numpy/Embree/scipy only when the command runs
    from impl_numpy.bench import probe_segments, run_bench

    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    threads = args.threads or os.cpu_count() or 1
    segments = probe_segments(scene, profile, args.probe_spp, 0)
    out = run_bench(scene, profile, spp=args.spp, probe_spp=args.probe_spp, threads=threads, segments=segments)
    mitsuba = mitsuba_figures(*segments, threads) if not args.no_mitsuba else \
        {"mitsuba_mrays_per_s": None, "mitsuba_unavailable": "skipped (--no-mitsuba)"}
    out["details"]["mitsuba"] = mitsuba.pop("mitsuba", {})
    out = {"probe_mrays_per_s": out.pop("probe_mrays_per_s"), **mitsuba, **out}
    if args.json:
        print(json.dumps(out))
    else:
        _print(out)
    return 0
