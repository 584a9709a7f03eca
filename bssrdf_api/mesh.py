"""Mesh objects (SPEC §5): a closed triangle mesh read from a file with trimesh, or made in code,
placed in the scene by units and a transform, checked before any job runs.

    [object]
    shape = "mesh"
    path = "ear.obj"              # OBJ, PLY, STL, glTF/GLB, relative to the scene file
    # generator = "fin"           # or a built-in mesh made in code (bssrdf_api.meshes), with
    # triangles = 100000          #   about this many triangles
    units = "mm"                  # mm (default) | cm | m | in: the file's unit of length
    scale = 1.0                   # a number, or [sx, sy, sz] (all > 0)
    rotation = [0.0, 0.0, 90.0]   # degrees about x, then y, then z (world axes)
    translation = [0.0, 0.0, 0.0] # mm

The vertices are ``translation + R (scale * units * v)``. The only change made to a file's mesh is
merging vertices at the same position (an STL file repeats them for every face); nothing else is
repaired: a mesh that is open, inconsistently or inwards oriented, or has degenerate faces is
refused (`bssrdf_api.mesh_check`). Meshes are remembered by content: a million triangles are read
and checked once per process.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from bssrdf_api.mesh_check import mesh_defect
from bssrdf_api.meshes import GENERATORS, MAX_TRIANGLES

UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
FORMATS = (".obj", ".ply", ".stl", ".gltf", ".glb")


@dataclass(frozen=True, eq=False)
class MeshObject:
    """A closed triangle mesh in scene millimetres: vertices (V, 3) float64, faces (F, 3) int64 wound
    counter-clockwise seen from outside, their unit outward normals (F, 3); read-only arrays."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    digest: str  # SHA-256 of what the mesh is made from and its placement: the scene's digest covers it
    source: str  # the file or the generator it came from

    def __repr__(self) -> str:
        return f"MeshObject({self.source}, {len(self.faces)} faces, digest {self.digest[:12]})"

    @property
    def size(self) -> float:
        return float(np.max(self.vertices.max(axis=0) - self.vertices.min(axis=0)))

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.vertices.max(axis=0) + self.vertices.min(axis=0))

    def triangles(self) -> np.ndarray:
        """The faces' corners (F, 3, 3) in mm: what another renderer needs of the object."""
        return self.vertices[self.faces]


class MeshError(ValueError):
    """A mesh that cannot be read or fails a check; `bssrdf_api.scene` names the field."""


def rotation_matrix(degrees) -> np.ndarray:
    """The rotation about x, then y, then z (world axes) by `degrees` (3,): ``Rz Ry Rx``."""
    rx, ry, rz = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return z @ y @ x


def placed_mesh(vertices, faces, source: str, scale=1.0, rotation=(0.0, 0.0, 0.0),
                translation=(0.0, 0.0, 0.0), made_by: str | None = None) -> MeshObject:
    """The mesh moved into the scene (`scale` includes the units), checked.

    Its digest hashes the vertices and faces as given (or `made_by`, a generator's name, arguments
    and code) and the placement's numbers, not the placed float64 vertices: those may differ in
    the last ulp between machines (SIMD sin and cos, BLAS kernels), the digest, which keys random
    streams and caches, must not.

    Raises
    ------
    MeshError
        Naming the defect and the first faces at fault (`bssrdf_api.mesh_check`).
    """
    given_v, f = np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64)
    made = made_by.encode() if made_by is not None else given_v.tobytes() + f.tobytes()
    placement = json.dumps([list(map(float, np.broadcast_to(scale, 3))), list(map(float, rotation)),
                            list(map(float, translation))])
    digest = hashlib.sha256(made + placement.encode()).hexdigest()
    v = given_v * np.asarray(scale, dtype=np.float64)
    v = v @ rotation_matrix(rotation).T + np.asarray(translation, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or len(v) == 0 or f.min(initial=0) < 0 or f.max(initial=0) >= len(v):
        raise MeshError("is not a triangle mesh (faces must index its vertices)")
    if not np.all(np.isfinite(v)):
        raise MeshError("has vertices that are not finite")
    problem = mesh_defect(v, f)
    if problem is not None:
        raise MeshError(problem)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for a in (v, f, n):
        a.setflags(write=False)
    return MeshObject(v, f, n, digest, source)


def read_mesh_file(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a mesh file (every mesh of a glTF scene, in its world placement),
    coincident vertices merged.

    Raises
    ------
    MeshError
        If the format is not one of `FORMATS` or trimesh cannot read it.
    """
    import trimesh
    if path.suffix.lower() not in FORMATS:
        raise MeshError(f"must be one of {', '.join(FORMATS)}, got {path.suffix or 'no extension'}")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds for a malformed file
        raise MeshError(f"cannot be read by trimesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError("holds no triangles")
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


@lru_cache(maxsize=8)
def mesh_from_file(path: str, stamp: tuple, scale: tuple, rotation: tuple, translation: tuple) -> MeshObject:
    """`read_mesh_file` placed and checked; remembered by path, its (size, mtime) `stamp` and the
    placement."""
    return placed_mesh(*read_mesh_file(Path(path)), path, scale, rotation, translation)


@lru_cache(maxsize=8)
def mesh_from_generator(name: str, triangles: int | None, scale: tuple, rotation: tuple,
                        translation: tuple) -> MeshObject:
    """A built-in mesh (`bssrdf_api.meshes.GENERATORS`) placed and checked; remembered."""
    if name not in GENERATORS:
        raise MeshError(f"must be one of {', '.join(GENERATORS)}, got {name!r}")
    if triangles is not None and not 100 <= triangles <= MAX_TRIANGLES:
        raise MeshError(f"triangles must be between 100 and {MAX_TRIANGLES}, got {triangles}")
    generate = GENERATORS[name]
    vertices, faces = generate() if triangles is None else generate(triangles)
    return placed_mesh(vertices, faces, f"generator {name}", scale, rotation, translation,
                       made_by=json.dumps(["generator", name, triangles, _generators_code()]))


@lru_cache(maxsize=1)
def _generators_code() -> str:
    """A hash of the generators' code (`bssrdf_api/meshes/`): a changed generator is another mesh."""
    folder = Path(__file__).with_name("meshes")
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()
