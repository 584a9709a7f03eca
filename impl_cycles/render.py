"""The `cycles` implementation's entry point: an image rendered by Blender Cycles itself.

Cycles runs its own algorithm (the BURLEY disk sampling of ``integrator/subsurface_disk.h``), so the
strategy argument is not used. The image is `BATCHES` independent Cycles renders of the scene, each
with its own seed and ``spp / BATCHES`` samples (`bssrdf_api.batches`: contiguous runs); their
average is the mean, their spread the variance of the mean and the third moment, and they are the
batch means, so the bias test, the MDB and the skewness guard read a Cycles image as they read ours
(docs/statistics.md). No per-pixel channel covariance is given: Cycles' blue-noise sampler
correlates the pixels of one render, which the pooled per-pixel test assumes independent, so the
bias test takes the channel covariance from the renders' image means (Hotelling's T^2, 15 dof). Cycles' pixel value is ``L_c(P) / pi`` (its exit
point is a white diffuse BSDF): the image holds pi times it. Cycles keeps no per-sample values, so
the image has no tail (its variance verdict is *unknown*).

`render_random_walk` renders the node's other method, RANDOM_WALK (a volumetric walk in the medium of
`bssrdf_api.cycles_random_walk`), the same way, and stores Cycles' radiance: the unit of the Mitsuba
ground truth it is compared with (docs/cycles.md).
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from bssrdf_api.batches import BATCHES, batch_counts
from bssrdf_api.errors import InputError
from bssrdf_api.files import atomic_write
from bssrdf_api.mesh import MeshObject
from bssrdf_api.results import PointEstimate, RenderResult
from bssrdf_api.scene import parse_scene
from bssrdf_api.rng import rng_for
from impl_cycles.install import BPY_VERSION, install_command, unavailable
from impl_cycles.job import HALFSPACE_MARGIN, SAMPLING_PATTERN, scene_job
from impl_cycles.process import run_child
from reference.render import primary_hits
from reference.surface import surface_normal

POINT_CAMERA_OFFSET = 1e-2  # mm: the camera of `estimate_point` sits this far out along N
POINT_PIXELS = 5  # Blender renders at least 4 x 4 pixels: an odd count puts the middle one's centre on P

ALGORITHM = f"Cycles (bpy {BPY_VERSION}) Subsurface Scattering, method BURLEY"


def require_cycles() -> None:
    """InputError (exit 2) naming why Cycles cannot run here and how to install it."""
    reason = unavailable()
    if reason is not None:
        raise InputError("--impl cycles", f"{reason}; install: {install_command()}")


def node_material(profile) -> dict:
    """The profile as the node's inputs; a profile the node cannot express is an InputError naming it."""
    node = getattr(profile, "cycles", None)
    if node is None:
        raise InputError("--profile", f"{profile.name!r} is not what Cycles' Subsurface Scattering node renders "
                                      "(one Burley lobe per channel): give cycles-burley:color=R:G:B,radius=R:G:B,scale=S")
    return {"kind": "burley", "color": list(node.color), "radius": list(node.radius), "scale": node.scale}


def batch_seeds(seed: int, *key) -> list[int]:
    """One Cycles seed per batch, drawn from the job's stream (`bssrdf_api.rng`)."""
    return [int(s) for s in rng_for(seed, *key, "cycles-seeds").integers(0, 2**31 - 1, BATCHES)]


def _job(scene, material: dict, rm_max: float, seeds, counts, threads=None, sampling_pattern=SAMPLING_PATTERN):
    """The child's job for `scene`, and the mask of the pixels that see the object (None for a mesh object:
    the reference cannot trace it, so Cycles' own coverage decides, `_mask`)."""
    if isinstance(scene.object, MeshObject):
        points, mask = np.zeros((0, 3)), None
    else:
        points, _, mask = primary_hits(scene)
    seen = points[mask] if mask is not None else points
    lo, hi = (seen.min(axis=0), seen.max(axis=0)) if len(seen) else (np.zeros(3), np.zeros(3))
    threads = max(1, int(threads) if threads else (os.cpu_count() or 1))
    return scene_job(scene, material, rm_max, lo, hi, seeds, counts, threads, sampling_pattern), mask


def render_material(scene, material: dict, rm_max: float, spp: int, seed: int, threads=None, key=(),
                    sampling_pattern=SAMPLING_PATTERN, factor: float = math.pi) -> RenderResult:
    """`BATCHES` Cycles renders of `scene` with `material` (impl_cycles.child), as one RenderResult: each
    Cycles pixel times `factor` (pi: `L_c(P)`; 1: Cycles' radiance)."""
    start = time.perf_counter()
    if int(spp) != spp or spp < BATCHES:
        raise InputError("--spp", f"cycles renders {BATCHES} independent images (one per batch): needs an integer "
                                  f">= {BATCHES}, got {spp!r}")
    if int(seed) != seed or seed < 0:
        raise InputError("--seed", f"must be an integer >= 0, got {seed!r}")
    require_cycles()
    counts = batch_counts(np.zeros(1, dtype=np.int64), int(spp))[0]
    job, mask = _job(scene, material, rm_max, batch_seeds(seed, scene.digest, *key), counts, threads, sampling_pattern)
    threads = job["threads"]
    rgba, seconds = run_child(job)
    renders = rgba[..., :3]
    if mask is None:  # a mesh: the pixels whose centre ray Cycles found the object in every render
        mask = (rgba[..., 3] > 0.5).all(axis=0)
    x = factor * renders * mask[None, :, :, None]                        # (B, H, W, 3)
    w = (counts / counts.sum())[:, None, None, None]
    mean = (w * x).sum(axis=0)
    dev = x - mean
    b = len(counts)
    var = (dev**2).sum(axis=0) / (b * (b - 1))
    m3 = (dev**3).sum(axis=0) / b**3
    algorithm = ALGORITHM if material["kind"] != "random_walk" else ALGORITHM.replace("BURLEY", "RANDOM_WALK")
    extra = {"algorithm": algorithm, "render_seconds": float(sum(seconds["wall"])),
             "render_cpu_seconds": float(sum(seconds["cpu"])), "renders": b, "threads": threads}
    return RenderResult(mean=mean, var=var, mask=mask, spp=int(spp), seconds=time.perf_counter() - start,
                        probe_rays=0, extra=extra, m3=m3, batches=np.moveaxis(x, 0, 2))


def render(scene, profile, strategy, spp, seed, progress=False, threads=None, sampling_pattern=SAMPLING_PATTERN) -> RenderResult:
    """Render the scene's camera view in Cycles with the node `profile` stands for (pixels unseen: 0,
    mask False); `strategy` is not used (Cycles has its own), `progress` neither."""
    material = node_material(profile)
    return render_material(scene, material, profile.rm_max, spp, seed, threads, key=(profile.spec,),
                           sampling_pattern=sampling_pattern)


def random_walk_material(node) -> dict:
    """The child's material for a `bssrdf_api.cycles_random_walk.RandomWalkNode`."""
    return {"kind": "random_walk", "color": list(node.color), "radius": list(node.radius), "scale": node.scale,
            "ior": node.ior, "roughness": node.roughness, "anisotropy": node.anisotropy}


def render_random_walk(scene, node, spp, seed, threads=None) -> RenderResult:
    """The scene's camera view in Cycles with the node's own random walk (method RANDOM_WALK): Cycles'
    radiance, as the Mitsuba ground truth stores it (no factor pi). The half-space's box has the ground
    truth's margin, `walk_margin`."""
    return render_material(scene, random_walk_material(node), walk_margin(node) / HALFSPACE_MARGIN, spp, seed,
                           threads, key=(node.spec,), factor=1.0)


def walk_margin(node) -> float:
    """The half-space box's margin, as impl_mitsuba.halfspace sizes it: 6 l, l = max over channels of
    max(1/sigma_t, min(1/sigma_tr, 100/sigma_t)), sigma_tr = sqrt(3 sigma_a sigma_t') (Jensen et al. 2001)."""
    sigma_t, alpha, g = node.coefficients()
    sigma_a = (1 - alpha) * sigma_t
    sigma_tr = np.sqrt(3 * sigma_a * (sigma_a + (1 - g) * alpha * sigma_t))
    diffusion = np.minimum(1 / sigma_tr, 100 / sigma_t)
    return 6.0 * float(np.max(np.maximum(1 / sigma_t, diffusion)))


def point_scene(scene, point):
    """`scene` seen by a small orthographic camera (`POINT_PIXELS`, 1 um pixels) looking at `point` along -N
    from just outside, its middle pixel's ray through `point`."""
    p = np.asarray(point, dtype=np.float64)
    n = surface_normal(scene.object, p)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    data = json.loads(json.dumps(scene.canonical))
    data["camera"] = {"type": "orthographic", "origin": (p + POINT_CAMERA_OFFSET * n).tolist(), "target": p.tolist(),
                      "up": np.cross(n, helper).tolist(), "width": 1e-3 * POINT_PIXELS,
                      "resolution": [POINT_PIXELS, POINT_PIXELS]}
    return parse_scene(data, source=scene.source)


def estimate_point(scene, profile, strategy, point, spp, seed) -> PointEstimate:
    """L_c(P) at `point` from Cycles: the middle pixel of `point_scene`, its error from the 16 renders."""
    r = render(point_scene(scene, point), profile, strategy, spp, seed, threads=None)
    i = POINT_PIXELS // 2
    if not r.mask[i, i]:
        raise InputError("--at", f"the camera ray towards {np.asarray(point).tolist()} does not reach it")
    return PointEstimate(value=r.mean[i, i], stderr=np.sqrt(r.var[i, i]), samples=r.spp, seconds=r.seconds,
                         probe_rays=0, warnings=r.warnings)


def export_blend(scene, profile, path, spp: int) -> None:
    """`scene` with the node `profile` stands for, as a .blend file that renders it at `spp` samples
    (Cycles' pixel value is L_c(P) / pi)."""
    require_cycles()
    job, _ = _job(scene, node_material(profile), profile.rm_max, [0], [int(spp)])
    atomic_write(path, lambda tmp: run_child(dict(job, seeds=[], samples=[]), blend=str(tmp),
                                             export_samples=int(spp)))
