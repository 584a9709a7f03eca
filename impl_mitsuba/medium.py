"""The homogeneous medium inside the translucent object, in millimetres.

A medium is given on the command line as a spec string, keys separated by
commas, per-channel values (R:G:B) separated by colons::

    sigma_t=20,albedo=0.99
    sigma_t=20:25:30,albedo=0.99:0.95:0.9,g=0.3,boundary=dielectric:1.4
    cycles-random-walk:color=0.8,radius=1,scale=1[,boundary=null]

or as a TOML file with the same keys (``sigma_t = 20.0`` or ``[20, 25, 30]``,
``boundary = "dielectric:1.4"``, and an optional ``name``).

- ``sigma_t`` extinction coefficient in 1/mm, > 0 (scalar or R:G:B);
- ``albedo`` single-scattering albedo sigma_s / sigma_t in [0, 1];
- ``g`` Henyey-Greenstein asymmetry in (-1, 1), default 0 (isotropic);
- ``boundary`` ``null`` (index-matched, the default), ``dielectric:IOR``, or ``cycles:IOR:ROUGHNESS``
  (Cycles' random-walk boundary: GGX refraction in, Lambertian out, `impl_mitsuba.cycles_boundary`).

``cycles-random-walk:...`` is the medium Blender's Subsurface Scattering node (method RANDOM_WALK)
walks in, with its boundary (`bssrdf_api.cycles_random_walk`); ``boundary=null`` puts that medium
behind an index-matched boundary instead.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_api.cycles_random_walk import PREFIX, parse_random_walk
from bssrdf_api.errors import InputError

KEYS = ("sigma_t", "albedo", "g", "boundary")


@dataclass(frozen=True, eq=False)
class Medium:
    """Homogeneous medium: extinction (1/mm) and albedo per RGB channel, HG phase, boundary."""

    sigma_t: np.ndarray  # (3,)
    albedo: np.ndarray   # (3,)
    g: float = 0.0
    boundary: str = "null"  # "null" | "dielectric" | "cycles"
    ior: float = 1.0
    name: str = ""
    roughness: float = 0.0  # "cycles": the entry's GGX alpha

    @property
    def spec(self) -> str:
        """Canonical spec string (parses back to the same medium; used in cache keys)."""
        parts = [f"sigma_t={_channels(self.sigma_t)}", f"albedo={_channels(self.albedo)}", f"g={self.g!r}"]
        parts.append({"null": "boundary=null", "dielectric": f"boundary=dielectric:{self.ior!r}",
                      "cycles": f"boundary=cycles:{self.ior!r}:{self.roughness!r}"}[self.boundary])
        return ",".join(parts)

    @property
    def mean_free_path(self) -> np.ndarray:
        """1 / sigma_t per channel (mm)."""
        return 1.0 / self.sigma_t

    @property
    def sigma_a(self) -> np.ndarray:
        return (1.0 - self.albedo) * self.sigma_t

    @property
    def diffusion_length(self) -> np.ndarray:
        """1 / sigma_tr per channel (mm); infinite without absorption.

        sigma_tr = sqrt(3 sigma_a sigma_t'), sigma_t' = sigma_a + (1 - g) sigma_s
        (Jensen et al. 2001, "A Practical Model for Subsurface Light Transport", §2.4).
        """
        sigma_s = self.albedo * self.sigma_t
        sigma_tr = np.sqrt(3.0 * self.sigma_a * (self.sigma_a + (1.0 - self.g) * sigma_s))
        with np.errstate(divide="ignore"):
            return np.where(sigma_tr > 0, 1.0 / sigma_tr, np.inf)


def parse_medium(spec_or_path: str | Path) -> Medium:
    """Build a `Medium` from a spec string or a TOML file path (raises `InputError`)."""
    text = str(spec_or_path)
    if text.startswith(PREFIX):
        return _random_walk(text)
    if "=" in text and not text.endswith(".toml"):
        fields = {}
        for item in text.split(","):
            key, eq, value = item.partition("=")
            key = key.strip()
            if not eq or not key:
                raise InputError("--medium", f"{item!r} is not KEY=VALUE (keys: {', '.join(KEYS)})")
            if key in fields:
                raise InputError(f"--medium {key}", "is given twice")
            fields[key] = value.strip()
        return _build(fields, "--medium ", name="")
    path = Path(text)
    if not path.is_file():
        raise InputError("--medium", f"{text!r} is neither a medium spec (sigma_t=..,albedo=..) nor a file")
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"medium {path}", f"cannot be read as TOML ({exc})") from None
    name = data.pop("name", path.stem)
    return _build(data, f"medium {path}: ", name=str(name))


def _build(fields: dict, where: str, name: str) -> Medium:
    unknown = sorted(set(fields) - set(KEYS))
    if unknown:
        raise InputError(f"{where}{unknown[0]}", f"unknown key (allowed: {', '.join(KEYS)})")
    for key in ("sigma_t", "albedo"):
        if key not in fields:
            raise InputError(f"{where}{key}", "is required")
    sigma_t = _vector(fields["sigma_t"], f"{where}sigma_t")
    if np.any(sigma_t <= 0):
        raise InputError(f"{where}sigma_t", f"must be > 0 (1/mm), got {sigma_t.tolist()}")
    albedo = _vector(fields["albedo"], f"{where}albedo")
    if np.any((albedo < 0) | (albedo > 1)):
        raise InputError(f"{where}albedo", f"must lie in [0, 1], got {albedo.tolist()}")
    g = _number(fields.get("g", 0.0), f"{where}g")
    if not -1.0 < g < 1.0:
        raise InputError(f"{where}g", f"must lie in (-1, 1), got {g}")
    boundary, ior, roughness = _boundary(fields.get("boundary", "null"), f"{where}boundary")
    return Medium(sigma_t, albedo, g, boundary, ior, name, roughness)


def _random_walk(text: str) -> Medium:
    """The medium of ``cycles-random-walk:...`` behind Cycles' boundary, or ``boundary=null`` (given last)."""
    node_text, boundary = text, None
    head, sep, tail = text.rpartition(",boundary=")
    if sep:
        node_text, boundary = head, tail
    node = parse_random_walk(node_text)
    sigma_t, albedo, g = node.coefficients()
    if boundary not in (None, "null"):
        raise InputError("--medium boundary", f"a cycles-random-walk medium takes boundary=null or none "
                                              f"(Cycles' own), got {boundary!r}")
    if boundary == "null":
        return Medium(sigma_t, albedo, g, "null", 1.0, node.spec + ",boundary=null")
    return Medium(sigma_t, albedo, g, "cycles", node.ior, node.spec, node.roughness)


def _vector(value, field: str) -> np.ndarray:
    if isinstance(value, str):
        items = value.split(":")
    elif isinstance(value, list):
        items = value
    else:
        items = [value]
    if len(items) not in (1, 3):
        raise InputError(field, f"needs one value or three (R:G:B), got {value!r}")
    out = np.array([_number(x, field) for x in items], dtype=np.float64)
    return np.broadcast_to(out, (3,)).copy()


def _number(value, field: str) -> float:
    if isinstance(value, bool):
        raise InputError(field, f"must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(field, f"must be finite, got {value!r}")
    return x


def _boundary(value, field: str) -> tuple[str, float, float]:
    """(kind, IOR, roughness) of ``null``, ``dielectric:IOR`` or ``cycles:IOR:ROUGHNESS``."""
    expected = "'null', 'dielectric:IOR' or 'cycles:IOR:ROUGHNESS'"
    if not isinstance(value, str):
        raise InputError(field, f"must be {expected}, got {value!r}")
    kind, *args = value.split(":")
    if kind == "null" and not args:
        return "null", 1.0, 0.0
    if (kind, len(args)) in (("dielectric", 1), ("cycles", 2)):
        eta = _number(args[0], field)
        if eta <= 0:
            raise InputError(field, f"IOR must be > 0, got {eta}")
        roughness = _number(args[1], field) if kind == "cycles" else 0.0
        if not 0.0 <= roughness <= 1.0:
            raise InputError(field, f"roughness must lie in [0, 1], got {roughness}")
        return kind, eta, roughness
    raise InputError(field, f"must be {expected}, got {value!r}")


def _channels(a: np.ndarray) -> str:
    values = [repr(float(x)) for x in a]
    return values[0] if len(set(values)) == 1 else ":".join(values)
