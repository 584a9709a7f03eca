"""Scene files (SPEC §5): TOML in millimetres, loaded into plain dataclasses.

Every implementation reads the same `Scene` and builds only what it needs
from it: analytic shapes (reference), triangle meshes (embree), a medium
inside shapes (Mitsuba). Validation happens here, once, with errors that
name the offending field.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import UNITS, MeshError, MeshObject, mesh_from_file, mesh_from_generator

BUILTIN_SCENES = ("plane", "sphere", "corner", "slab", "slab-thin", "slab-thick")
BUILTIN_MESH_SCENES = ("fin", "crease", "pleat", "bumpy", "bumpy-1m")  # meshes made in code (bssrdf_api/meshes/)


@dataclass(frozen=True, eq=False)
class Sphere:
    center: np.ndarray
    radius: float

    @property
    def size(self) -> float:
        return 2.0 * self.radius


@dataclass(frozen=True, eq=False)
class Box:
    min: np.ndarray
    max: np.ndarray

    @property
    def size(self) -> float:
        return float(np.max(self.max - self.min))


@dataclass(frozen=True, eq=False)
class HalfSpace:
    """The solid z <= center[2]; its surface is the plane through `center`."""

    center: np.ndarray

    @property
    def size(self) -> float:
        return 1.0  # unbounded: tolerances are taken relative to 1 mm


@dataclass(frozen=True, eq=False)
class Rectangle:
    """An opaque black occluder: four corners in order around the rectangle."""

    corners: np.ndarray  # (4, 3)


@dataclass(frozen=True, eq=False)
class DirectionalLight:
    direction: np.ndarray  # unit vector towards the light
    irradiance: np.ndarray  # (3,)


@dataclass(frozen=True, eq=False)
class OrthographicCamera:
    origin: np.ndarray
    target: np.ndarray
    up: np.ndarray
    width: float
    resolution: tuple[int, int]  # (width, height) in pixels

    @property
    def height(self) -> float:
        return self.width * self.resolution[1] / self.resolution[0]


@dataclass(frozen=True, eq=False)
class Scene:
    name: str
    object: Sphere | Box | HalfSpace | MeshObject
    lights: tuple[DirectionalLight, ...]
    occluders: tuple[Rectangle, ...]
    camera: OrthographicCamera
    source: str = ""
    canonical: dict = field(default_factory=dict, repr=False)

    @property
    def digest(self) -> str:
        """SHA-256 of the parsed scene: identical for identical content (a mesh's vertices and faces,
        not the path of its file)."""
        data = self.canonical
        if isinstance(self.object, MeshObject):
            data = dict(data, object={k: v for k, v in data["object"].items() if k != "path"},
                        mesh=self.object.digest)
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def translated(self, offset) -> "Scene":
        """The same scene moved by `offset` (stability tests on large coordinates)."""
        data = json.loads(json.dumps(self.canonical))
        off = [float(o) for o in offset]
        obj = data["object"]
        for key in ("center", "min", "max"):
            if key in obj:
                obj[key] = [a + b for a, b in zip(obj[key], off)]
        if obj["shape"] == "mesh":
            obj["translation"] = [a + b for a, b in zip(obj.get("translation", [0.0] * 3), off)]
        for occ in data.get("occluders", []):
            occ["corners"] = [[a + b for a, b in zip(c, off)] for c in occ["corners"]]
        cam = data["camera"]
        for key in ("origin", "target"):
            cam[key] = [a + b for a, b in zip(cam[key], off)]
        data["name"] = f"{data['name']}+{off}"
        return parse_scene(data, source=self.source)

    def with_resolution(self, resolution: tuple[int, int] | None) -> "Scene":
        """The same view at ``resolution = (width, height)`` pixels (None keeps the scene's own)."""
        if resolution is None:
            return self
        data = json.loads(json.dumps(self.canonical))
        data["camera"]["resolution"] = [int(r) for r in resolution]
        return parse_scene(data, source=self.source)


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a built-in scene by name or a TOML scene file by path."""
    text, source = _read_scene_text(str(name_or_path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"scene {source}", f"not valid TOML ({exc})") from None
    return parse_scene(data, source=source)


def _read_scene_text(name: str) -> tuple[str, str]:
    if name in BUILTIN_SCENES + BUILTIN_MESH_SCENES:
        return resources.files("bssrdf_api").joinpath(f"scenes/{name}.toml").read_text(), name
    path = Path(name)
    if not path.is_file():
        known = ", ".join(BUILTIN_SCENES + BUILTIN_MESH_SCENES)
        raise InputError("--scene", f"{name!r} is neither a built-in scene ({known}) nor a file")
    try:
        return path.read_text(), str(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"scene {path}", f"cannot be read ({exc})") from None


def parse_scene(data: dict, source: str = "<dict>") -> Scene:
    """Validate a scene dictionary (the parsed TOML) and build the `Scene`."""
    p = _Fields(source)
    p.only(data, "", {"name", "object", "lights", "occluders", "camera"})
    name = p.string(data, "name")
    obj = _parse_object(p, p.table(data, "object"))
    if isinstance(obj, MeshObject):  # the file's path as found: the scene can be parsed again from anywhere
        data = dict(data, object=dict(data["object"], **({"path": obj.source} if "path" in data["object"] else {})))
    lights_data = data.get("lights", [])
    if not isinstance(lights_data, list) or not lights_data:
        raise p.error("lights", "needs at least one [[lights]] table")
    lights = tuple(_parse_light(p, p.item(lights_data, "lights", i), f"lights[{i}]")
                   for i in range(len(lights_data)))
    occ_data = data.get("occluders", [])
    if not isinstance(occ_data, list):
        raise p.error("occluders", "must be an array of tables [[occluders]]")
    occluders = tuple(_parse_rectangle(p, p.item(occ_data, "occluders", i), f"occluders[{i}]")
                      for i in range(len(occ_data)))
    camera = _parse_camera(p, p.table(data, "camera"))
    return Scene(name=name, object=obj, lights=lights, occluders=occluders, camera=camera,
                 source=source, canonical=_canonical(data))


def _canonical(value, key: str = ""):
    """The parsed TOML with every number a float (``radius = 1`` and ``1.0`` are one scene),
    except the pixel counts of ``resolution``."""
    if isinstance(value, dict):
        return {k: _canonical(v, k) for k, v in value.items()}
    if isinstance(value, list):
        return [_canonical(v, key) for v in value]
    if isinstance(value, int) and not isinstance(value, bool) and key not in ("resolution", "triangles"):
        return float(value)
    return value


def _parse_object(p: "_Fields", t: dict):
    shape = p.string(t, "shape", "object.shape")
    if shape == "sphere":
        p.only(t, "object", {"shape", "center", "radius"})
        radius = p.number(t, "radius", "object.radius")
        if radius <= 0:
            raise p.error("object.radius", f"must be > 0, got {radius}")
        return Sphere(p.vector(t, "center", "object.center"), radius)
    if shape == "box":
        p.only(t, "object", {"shape", "min", "max"})
        lo, hi = p.vector(t, "min", "object.min"), p.vector(t, "max", "object.max")
        if np.any(hi <= lo):
            raise p.error("object.max", f"must exceed object.min on every axis, got min={lo.tolist()} max={hi.tolist()}")
        return Box(lo, hi)
    if shape == "halfspace":
        p.only(t, "object", {"shape", "center"})
        center = p.vector(t, "center", "object.center") if "center" in t else np.zeros(3)
        return HalfSpace(center)
    if shape == "mesh":
        return _parse_mesh(p, t)
    raise p.error("object.shape", f"must be 'sphere', 'box', 'halfspace' or 'mesh', got {shape!r}")


def _parse_mesh(p: "_Fields", t: dict) -> MeshObject:
    """A mesh object (`bssrdf_api.mesh`): a file or a generator, its units and placement, checked."""
    p.only(t, "object", {"shape", "path", "generator", "triangles", "units", "scale", "rotation", "translation"})
    if ("path" in t) == ("generator" in t):
        raise p.error("object.path", "give exactly one of path (a mesh file) and generator (a built-in mesh)")
    units = t.get("units", "mm")
    if units not in UNITS:
        raise p.error("object.units", f"must be one of {', '.join(UNITS)}, got {units!r}")
    if isinstance(t.get("scale"), list):
        scale = p.vector(t, "scale", "object.scale")
    else:
        scale = np.full(3, p.number(t, "scale", "object.scale") if "scale" in t else 1.0)
    if np.any(scale <= 0):
        raise p.error("object.scale", f"must be > 0 (a mirror would turn the mesh inside out), got {t['scale']!r}")
    rotation = p.vector(t, "rotation", "object.rotation") if "rotation" in t else np.zeros(3)
    translation = p.vector(t, "translation", "object.translation") if "translation" in t else np.zeros(3)
    place = tuple(scale * UNITS[units]), tuple(rotation), tuple(translation)
    triangles = t.get("triangles")
    if triangles is not None and (isinstance(triangles, bool) or not isinstance(triangles, int)
                                  or "generator" not in t):
        raise p.error("object.triangles", f"must be an integer, with a generator only, got {triangles!r}")
    if "path" in t:
        path = p.path(t, "path", "object.path")
    try:
        if "generator" in t:
            return mesh_from_generator(p.string(t, "generator", "object.generator"), triangles, *place)
        return mesh_from_file(str(path), (path.stat().st_size, path.stat().st_mtime_ns), *place)
    except MeshError as exc:
        field = "object.generator" if "generator" in t else "object.path"
        raise p.error(field, f"{t.get('path') or t.get('generator')}: {exc}") from None


def _parse_light(p: "_Fields", t: dict, where: str) -> DirectionalLight:
    p.only(t, where, {"type", "direction", "irradiance"})
    kind = p.string(t, "type", f"{where}.type")
    if kind != "directional":
        raise p.error(f"{where}.type", f"only 'directional' is supported, got {kind!r}")
    direction = p.vector(t, "direction", f"{where}.direction")
    norm = float(np.linalg.norm(direction))
    if norm < 1e-12:
        raise p.error(f"{where}.direction", "must be a non-zero vector")
    irradiance = p.vector(t, "irradiance", f"{where}.irradiance")
    if np.any(irradiance < 0):
        raise p.error(f"{where}.irradiance", f"must be >= 0, got {irradiance.tolist()}")
    return DirectionalLight(direction / norm, irradiance)


def _parse_rectangle(p: "_Fields", t: dict, where: str) -> Rectangle:
    p.only(t, where, {"shape", "corners"})
    shape = p.string(t, "shape", f"{where}.shape")
    if shape != "rectangle":
        raise p.error(f"{where}.shape", f"only 'rectangle' is supported, got {shape!r}")
    corners = t.get("corners")
    if not isinstance(corners, list) or len(corners) != 4:
        raise p.error(f"{where}.corners", "needs exactly four [x, y, z] corners")
    c = np.array([p.as_vector(v, f"{where}.corners[{i}]") for i, v in enumerate(corners)])
    e1, e2 = c[1] - c[0], c[3] - c[0]
    scale = max(np.linalg.norm(e1), np.linalg.norm(e2))
    if scale == 0 or np.linalg.norm(np.cross(e1, e2)) < 1e-9 * scale**2:
        raise p.error(f"{where}.corners", "are degenerate (zero area)")
    if np.linalg.norm(c[2] - (c[1] + c[3] - c[0])) > 1e-6 * scale or abs(np.dot(e1, e2)) > 1e-6 * scale**2:
        raise p.error(f"{where}.corners", "must be the corners of a rectangle, in order")
    return Rectangle(c)


def _parse_camera(p: "_Fields", t: dict) -> OrthographicCamera:
    p.only(t, "camera", {"type", "origin", "target", "up", "width", "resolution"})
    kind = p.string(t, "type", "camera.type")
    if kind != "orthographic":
        raise p.error("camera.type", f"only 'orthographic' is supported, got {kind!r}")
    origin, target, up = (p.vector(t, k, f"camera.{k}") for k in ("origin", "target", "up"))
    view = target - origin
    if np.linalg.norm(view) < 1e-12:
        raise p.error("camera.target", "must differ from camera.origin")
    if np.linalg.norm(np.cross(view, up)) < 1e-9 * np.linalg.norm(view) * max(np.linalg.norm(up), 1e-300):
        raise p.error("camera.up", "must not be parallel to the viewing direction")
    width = p.number(t, "width", "camera.width")
    if width <= 0:
        raise p.error("camera.width", f"must be > 0, got {width}")
    res = t.get("resolution")
    if (not isinstance(res, list) or len(res) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in res)):
        raise p.error("camera.resolution", f"must be two positive integers, got {res!r}")
    return OrthographicCamera(origin, target, up, width, (res[0], res[1]))


class _Fields:
    """Typed field access that raises `InputError` naming the field."""

    def __init__(self, source: str):
        self.source = source

    def error(self, field: str, problem: str) -> InputError:
        return InputError(f"scene {self.source}: {field}", problem)

    def only(self, t: dict, where: str, allowed: set[str]) -> None:
        extra = sorted(set(t) - allowed)
        if extra:
            name = f"{where}.{extra[0]}" if where else extra[0]
            raise self.error(name, f"unknown field (allowed: {', '.join(sorted(allowed))})")

    def table(self, t: dict, key: str) -> dict:
        v = t.get(key)
        if not isinstance(v, dict):
            raise self.error(key, f"missing [{key}] table")
        return v

    def item(self, items: list, where: str, i: int) -> dict:
        if not isinstance(items[i], dict):
            raise self.error(f"{where}[{i}]", "must be a table")
        return items[i]

    def string(self, t: dict, key: str, name: str | None = None) -> str:
        v = t.get(key)
        if not isinstance(v, str) or not v:
            raise self.error(name or key, f"must be a non-empty string, got {v!r}")
        return v

    def number(self, t: dict, key: str, name: str) -> float:
        v = t.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(name, f"must be a finite number, got {v!r}")
        return float(v)

    def path(self, t: dict, key: str, name: str) -> Path:
        """A file named relative to the scene file's folder (or as given when absolute)."""
        path = Path(self.string(t, key, name))
        if not path.is_absolute() and Path(self.source).is_file():
            path = Path(self.source).resolve().parent / path
        if not path.is_file():
            raise self.error(name, f"no such file: {path}")
        return path.resolve()

    def vector(self, t: dict, key: str, name: str) -> np.ndarray:
        if key not in t:
            raise self.error(name, "is missing")
        return self.as_vector(t[key], name)

    def as_vector(self, v, name: str) -> np.ndarray:
        if (not isinstance(v, list) or len(v) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            raise self.error(name, f"must be three numbers [x, y, z], got {v!r}")
        a = np.array(v, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise self.error(name, f"must be finite, got {v!r}")
        return a
