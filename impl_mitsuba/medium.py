"""The homogeneous medium inside the translucent object, in millimetres.

A medium is given on the command line as a spec string, keys separated by
commas, per-channel values (R:G:B) separated by colons::

    sigma_t=20,albedo=0.99
    sigma_t=20:25:30,albedo=0.99:0.95:0.9,g=0.3,boundary=dielectric:1.4

or as a TOML file with the same keys (``sigma_t = 20.0`` or ``[20, 25, 30]``,
``boundary = "dielectric:1.4"``, and an optional ``name``).

- ``sigma_t`` extinction coefficient in 1/mm, > 0 (scalar or R:G:B);
- ``albedo`` single-scattering albedo sigma_s / sigma_t in [0, 1];
- ``g`` Henyey-Greenstein asymmetry in (-1, 1), default 0 (isotropic);
- ``boundary`` ``null`` (index-matched, the default) or ``dielectric:IOR``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_api.errors import InputError

KEYS = ("sigma_t", "albedo", "g", "boundary")


@dataclass(frozen=True, eq=False)
class Medium:
    """Homogeneous medium: extinction (1/mm) and albedo per RGB channel, HG phase, boundary."""

    sigma_t: np.ndarray  # (3,)
    albedo: np.ndarray   # (3,)
    g: float = 0.0
    boundary: str = "null"  # "null" | "dielectric"
    ior: float = 1.0
    name: str = ""

    @property
    def spec(self) -> str:
        """Canonical spec string (parses back to the same medium; used in cache keys)."""
        parts = [f"sigma_t={_channels(self.sigma_t)}", f"albedo={_channels(self.albedo)}", f"g={self.g!r}"]
        parts.append("boundary=null" if self.boundary == "null" else f"boundary=dielectric:{self.ior!r}")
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
    boundary, ior = _boundary(fields.get("boundary", "null"), f"{where}boundary")
    return Medium(sigma_t, albedo, g, boundary, ior, name)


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


def _boundary(value, field: str) -> tuple[str, float]:
    if not isinstance(value, str):
        raise InputError(field, f"must be 'null' or 'dielectric:IOR', got {value!r}")
    kind, sep, ior = value.partition(":")
    if kind == "null" and not sep:
        return "null", 1.0
    if kind == "dielectric" and sep:
        eta = _number(ior, field)
        if eta <= 0:
            raise InputError(field, f"IOR must be > 0, got {eta}")
        return "dielectric", eta
    raise InputError(field, f"must be 'null' or 'dielectric:IOR', got {value!r}")


def _channels(a: np.ndarray) -> str:
    values = [repr(float(x)) for x in a]
    return values[0] if len(set(values)) == 1 else ":".join(values)
