"""`bssrdf-bench score IMAGE.exr`: the job metrics of an image rendered outside the harness.

The image follows the scene's camera pixel for pixel (SPEC §5, §6): channels
``R G B`` hold L_c(P) (against the exact value) or L_c(P)/pi (against a
ground truth), and optional ``var.R var.G var.B`` the variance of each pixel's
mean. Without the variances only the error metrics are computed (the bias
test needs them). Optional ``batch.<b>.R/G/B`` channels (bssrdf_api.exr) give
the bias test its batch means; they need ``--spp`` (or the ``spp`` of a
harness-written header), the samples per pixel, to know each batch's count.
``--store`` records the image as the one job of a run of its own, so that
``report`` shows it. An image with NaN or Inf pixels where the reference is finite is *broken*
(metrics.job.broken_pixels): no metric is computed from it. ``--fail-on-bias`` exits 1 when the
image is biased or broken, for a renderer's own CI (docs/external.md).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.exr import read_exr, readable_exr, split_batches, split_channels, split_third_moment, write_exr
from bssrdf_api.registry import GROUND_TRUTH, implementation_names
from bssrdf_api.results import RenderResult
from bssrdf_api.scene import load_scene
from bssrdf_bench.options import add_scene_profile
from reference.profile import parse_profile
from reference.render import primary_hits
from metrics.job import broken_text, job_metrics_and_maps

HELP = "score an outside OpenEXR image of a scene's camera view against the exact value or a ground truth"
EXIT_BIASED = 1  # --fail-on-bias: the image is biased (bias_detected) or broken
EXR_MAGIC = b"\x76\x2f\x31\x01"
UNKNOWN_SPP = 2  # the variance-channel test needs spp >= 2; spp itself matters only to batch means
SHOWN = ("bias", "bias_p_sidak", "bias_p_run", "bias_detected", "bias_mdb", "bias_batches", "bias_skewness",
         "bias_constant", "variance_finite",
         "relmse", "rmse", "ssim", "flip", "variance_mean", "nan_count", "inf_count", "broken_nan", "broken_inf")
NO_VARIANCE = "no var.R var.G var.B channels: error metrics only; the bias test needs the variance of each pixel's mean"


def add_arguments(parser) -> None:
    parser.add_argument("image", metavar="IMAGE", help="OpenEXR file: R G B [var.R var.G var.B]")
    add_scene_profile(parser)
    parser.add_argument("--reference", default="exact", choices=("exact",),
                        help="exact (default); a ground truth is chosen with --medium")
    parser.add_argument("--medium", help="score against Mitsuba's ground truth of this medium (pixel value L/pi)")
    parser.add_argument("--gt-spp", type=int, help="samples per pixel of that ground truth")
    parser.add_argument("--spp", type=int, help="samples per pixel behind the variances (default: from the header)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--store", help="record the image as a job of a run of its own in this results store")
    parser.add_argument("--label", help="the implementation name the stored job gets (with --store)")
    parser.add_argument("--fail-on-bias", action="store_true",
                        help=f"exit {EXIT_BIASED} when the image is biased or broken (default: exit 0 once scored)")


def _check_args(args) -> None:
    if (args.medium is None) != (args.gt_spp is None):
        raise InputError("--gt-spp" if args.medium else "--medium", "--medium and --gt-spp go together")
    if args.gt_spp is not None and args.gt_spp < 2:
        raise InputError("--gt-spp", f"must be >= 2, got {args.gt_spp}")
    if args.spp is not None and args.spp < 1:
        raise InputError("--spp", f"must be >= 1, got {args.spp}")
    if (args.store is None) != (args.label is None):
        raise InputError("--label" if args.store else "--store", "--store and --label go together")
    if args.label is not None and (not args.label.strip() or "|" in args.label):
        raise InputError("--label", f"must be a non-empty name without '|', got {args.label!r}")
    if args.label in implementation_names() + GROUND_TRUTH:
        raise InputError("--label", f"{args.label!r} is a registered implementation; choose another name")


def read_image(path: str, resolution: tuple[int, int]):
    """Mean (H, W, 3), variance of the mean (H, W, 3) or None, batch means (H, W, B, 3) or None
    (``batch.<b>.R/G/B``, bssrdf_api.exr) and the harness header (or {})."""
    p = Path(path)
    if not p.is_file():
        raise InputError("IMAGE", f"{path}: no such file")
    with open(p, "rb") as f:
        if f.read(4) != EXR_MAGIC:
            raise InputError("IMAGE", f"{path} is not an OpenEXR file")
    channels, header = read_exr(p)
    missing = [c for c in "RGB" if c not in channels]
    if missing:
        raise InputError("IMAGE", f"{path} lacks channels {' '.join(missing)} (has {' '.join(sorted(channels))})")
    w, h = resolution
    if channels["R"].shape != (h, w):
        raise InputError("IMAGE", f"{path} is {channels['R'].shape[1]}x{channels['R'].shape[0]} pixels; "
                                  f"the scene's camera is {w}x{h}")
    mean = np.stack([channels[c].astype(np.float64) for c in "RGB"], axis=-1)
    have = [c for c in "RGB" if f"var.{c}" in channels]
    if have and len(have) < 3:
        raise InputError("IMAGE", f"{path} has var.{', var.'.join(have)} but not all of var.R var.G var.B")
    var = np.stack([channels[f"var.{c}"].astype(np.float64) for c in "RGB"], axis=-1) if have else None
    return mean, var, split_batches(channels), split_third_moment(channels), header


def check_seen(var: np.ndarray, batches: np.ndarray | None, mask: np.ndarray, path: str) -> None:
    """The pixels the camera sees: variances neither NaN nor negative, batch means not NaN."""
    seen = var[mask]
    for problem, bad in (("NaN", np.isnan(seen)), ("negative", seen < 0)):
        if bad.any():
            raise InputError("IMAGE", f"{path}: {int(bad.sum())} {problem} variances (var.R var.G var.B) "
                                      "in pixels the camera sees")
    if batches is not None and np.isnan(batches[mask]).any():
        raise InputError("IMAGE", f"{path}: NaN batch means (batch.<b>.R/G/B) in pixels the camera sees")


def _reference(args, scene, profile):
    """The reference (`suites.jobs.Reference`), its image (mean, var or None, mask) as the runner's cache
    stores it (float32), and that cache file's channels and header. Bad input raises InputError."""
    from suites.jobs import Reference
    from suites.worker import stored

    meta = {"kind": "exact" if args.medium is None else "ground-truth", "scene_digest": scene.digest}
    if args.medium is None:
        from reference.exact import exact_image
        ref = Reference("exact", args.scene, None, profile=args.profile, scene_src=args.scene,
                        profile_src=args.profile)
        mean, mask = exact_image(scene, profile)
        channels = {**{c: mean[..., i] for i, c in enumerate("RGB")}, "mask": mask}
    else:
        from impl_mitsuba.ground_truth import render_ground_truth
        from impl_mitsuba.medium import parse_medium
        ref = Reference("ground-truth", args.scene, None, medium=args.medium, spp=args.gt_spp,
                        scene_src=args.scene, medium_src=args.medium)
        result = render_ground_truth(scene, parse_medium(args.medium), args.gt_spp, ref.derived_seed)
        channels = result.channels()
        meta.update(spp=args.gt_spp, seed=ref.derived_seed, warnings=list(result.warnings))
    channels = stored(channels)
    return ref, split_channels(channels), (channels, dict(meta, identity=ref.identity))


def _spp(args, header) -> int | None:
    if args.spp is not None:
        return args.spp
    spp = header.get("spp")
    return spp if isinstance(spp, int) and spp >= 1 else None


def score(args) -> dict:
    """Read, check and score the image; nothing is written. The metrics, notes and what `--store` needs."""
    _check_args(args)
    scene, profile = load_scene(args.scene), parse_profile(args.profile)
    mean, var, batches, m3, header = read_image(args.image, scene.camera.resolution)
    has_var = var is not None
    if has_var:  # before the reference is computed: bad input costs nothing
        check_seen(var, batches, primary_hits(scene)[2], args.image)
    ref, (ref_mean, ref_var, mask), ref_file = _reference(args, scene, profile)
    notes = []
    spp = _spp(args, header)
    if not has_var:
        notes.append(NO_VARIANCE)
        var, batches, m3 = np.full(mean.shape, np.nan), None, None
    elif spp is None:
        notes.append("spp unknown (give --spp): batch means and m3 are not used; the bias test used the variances")
        batches = m3 = None  # which samples a batch holds, and M2 from var, follow from spp
    seen = mask[..., None]
    result = RenderResult(mean=np.where(seen, mean, 0.0), var=np.where(seen, var, 0.0), mask=mask,
                          spp=(spp or UNKNOWN_SPP) if has_var else 1, seconds=math.nan, probe_rays=0,
                          batches=None if batches is None else np.where(seen[..., None], batches, 0.0),
                          m3=None if m3 is None else np.where(seen, m3, 0.0))
    metrics, maps = job_metrics_and_maps(result, ref_mean, mask, ref_var)
    return {"metrics": metrics, "maps": maps, "notes": notes, "spp": spp, "pixels": int(mask.sum()), "result": result,
            "reference": ref, "reference_file": ref_file}


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def store_job(args, scored: dict) -> tuple[str, str]:
    """Record the scored image as the one job of a new run ``score``: (run_id, job_key)."""
    from suites.runner import image_path, new_run_id, provenance
    from suites.store import Store
    from suites.suite import Suite
    from suites.worker import reference_content

    source_sha = file_sha256(args.image)
    ref = scored["reference"]
    compare = "exact" if ref.kind == "exact" else f"ground-truth@{ref.spp}"
    key = (f"impl={args.label}|scene={args.scene}|" + (f"profile={args.profile}" if ref.kind == "exact"
                                                       else f"medium={args.medium}")
           + f"|strategy=external|image={source_sha[:16]}|compare={compare}")
    suite = Suite(name="score", description=f"outside image {args.image}", source=str(args.image), jobs=())
    store = Store(args.store)
    run_id = new_run_id("score")
    store.start_run(run_id, "score", hashlib.sha256(key.encode()).hexdigest(), provenance(suite))
    root = store.root
    exact_rel = f"cache/{ref.cache_name(reference_content(ref))}"
    if not readable_exr(root / exact_rel):
        write_exr(root / exact_rel, *scored["reference_file"])
    image_rel = image_path(run_id, SimpleNamespace(key=key))
    write_exr(root / image_rel, {**scored["result"].channels(), **scored["maps"]},
              {"job_key": key, "impl": args.label, "source": str(args.image), "source_sha256": source_sha})
    row = {"job_key": key, "scene": args.scene, "profile": args.profile if ref.kind == "exact" else None,
           "medium": args.medium, "impl": args.label, "strategy": "external",
           "spp": scored["spp"] or 0, "seed": None,  # spp 0: not known
           "params": {"source": str(args.image), "source_sha256": source_sha, "compare": ref.kind,
                      "reference_spp": ref.spp},
           "status": "ok", "error": None, "seconds": None, "probe_rays": None, "image_path": image_rel,
           "image_sha256": file_sha256(root / image_rel), "exact_path": exact_rel,
           "exact_sha256": file_sha256(root / exact_rel), "warnings": scored["notes"],
           "finished_at": None}
    store.add_job(run_id, row, scored["metrics"])
    store.set_run_status(run_id, "complete", ended=True)
    store.close()
    return run_id, key


def _json(values):
    """NaN as null (JSON has no NaN)."""
    def one(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    return {k: one(v) for k, v in values.items()} if isinstance(values, dict) else [one(v) for v in values]


def _text(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def verdict(m: dict) -> str:
    """One word for the image: ``broken: …`` (metrics.job.broken_text), ``biased``, ``no bias detected``
    or ``not tested`` (no p-value: see the notes and docs/statistics.md)."""
    broken = broken_text(m)
    if broken:
        return broken
    if m.get("bias_detected") == 1:
        return "biased"
    return "no bias detected" if m.get("bias_detected") == 0 else "not tested"


def run(args) -> int:
    scored = score(args)
    stored = store_job(args, scored) if args.store else None
    m = scored["metrics"]
    shown = {name: m[name] for name in SHOWN if name in m}
    said = verdict(m)
    failed = args.fail_on_bias and (said == "biased" or said.startswith("broken"))
    if args.json:
        print(json.dumps({"verdict": said, "metrics": _json(shown),
                          "bias_ci": _json([m["bias_ci_low"], m["bias_ci_high"]]),
                          "pixels": scored["pixels"], "spp": scored["spp"], "notes": scored["notes"],
                          "run_id": stored[0] if stored else None, "job_key": stored[1] if stored else None}))
        return EXIT_BIASED if failed else 0
    print(f"{args.image}: {scored['pixels']} pixels scored against {scored['reference'].identity}: {said}")
    for name, value in shown.items():
        extra = f"  [{_text(m['bias_ci_low'])}, {_text(m['bias_ci_high'])}]" if name == "bias" else ""
        print(f"  {name:15s} {_text(value)}{extra}")
    for note in scored["notes"]:
        print(f"note: {note}")
    if stored:
        print(f"stored as run {stored[0]} in {args.store}")
    return EXIT_BIASED if failed else 0
