"""`bssrdf-bench points`: the shading point P, normal N and mask of every pixel, for an outside renderer.

The points are the harness's own: the first crossing of each pixel-centre
camera ray with the object (`reference.render.primary_hits`), projected
exactly onto the surface (`reference.exact.value.on_surface`), the points the
exact image and the reference render use; on a mesh object, the fast path's (Embree's first hit,
refined on the face's plane in float64, with the face's normal: `impl_numpy.mesh_primary`).
docs/external.md.

- ``.npz`` (float64): arrays ``P`` (H, W, 3), ``N`` (H, W, 3), ``mask`` (H, W) bool and
  ``scene``, ``scene_digest``, ``resolution`` (W, H);
- ``.exr`` (float32, so P is rounded to about 6e-8 of its magnitude): channels
  ``P.X P.Y P.Z N.X N.Y N.Z mask`` and the same fields in the header.

Unseen pixels hold 0 with mask 0.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.exr import write_exr
from bssrdf_api.files import atomic_write, output_file
from bssrdf_api.mesh import MeshObject
from bssrdf_api.scene import load_scene
from impl_numpy.mesh_primary import mesh_view
from reference.exact.value import on_surface
from reference.render import primary_hits

HELP = "write every pixel's shading point P, normal N and mask (.exr or .npz) for an outside renderer"
SUFFIXES = (".exr", ".npz")


def add_arguments(parser) -> None:
    parser.add_argument("--scene", required=True, help="built-in scene name or TOML scene file")
    parser.add_argument("--out", required=True, help="output file, .npz (float64) or .exr (float32)")


def shading_points(scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P (H, W, 3) on the surface, N (H, W, 3) outward, mask (H, W): unseen pixels 0."""
    if isinstance(scene.object, MeshObject):
        return mesh_view(scene)
    points, normals, mask = primary_hits(scene)
    P, N = np.zeros(points.shape), np.zeros(normals.shape)
    if mask.any():
        P[mask] = on_surface(scene.object, points[mask], normals[mask])
        N[mask] = normals[mask]
    return P, N, mask


def run(args) -> int:
    out = output_file(args.out)
    if out.suffix.lower() not in SUFFIXES:
        raise InputError("--out", f"must name a .npz or .exr file, got {args.out!r}")
    scene = load_scene(args.scene)
    P, N, mask = shading_points(scene)
    header = {"scene": scene.name, "scene_digest": scene.digest, "resolution": list(scene.camera.resolution)}
    if out.suffix.lower() == ".npz":
        def write(tmp):
            with open(tmp, "wb") as f:  # a file object: savez would add ".npz" to the temporary name
                np.savez(f, P=P, N=N, mask=mask, **header)
        atomic_write(out, write)
    else:
        channels = {f"{name}.{axis}": a[..., i] for name, a in (("P", P), ("N", N)) for i, axis in enumerate("XYZ")}
        write_exr(out, {**channels, "mask": mask.astype(np.float32)}, header)
    print(f"{out}: {scene.name}, {int(mask.sum())} of {mask.size} pixels on the object")
    return 0
