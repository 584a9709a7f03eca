"""Blender's Subsurface Scattering node, method RANDOM_WALK, as the homogeneous medium Cycles walks in.

``cycles-random-walk:color=R:G:B,radius=R:G:B,scale=S,ior=I,roughness=A,anisotropy=G`` means what the
node with those inputs renders in Cycles 5.0 (blender/cycles read before 695bae346, which added the
Van de Hulst mapping of 5.2; the bpy 5.0.1 build renders it, docs/cycles.md):

- ``svm/closure.h`` (``CLOSURE_BSSRDF_RANDOM_WALK_ID``): ``radius = max(Radius * Scale, 0)``,
  ``albedo`` = Color, ``ior`` = IOR, ``alpha`` = ``saturate(Roughness)``, ``anisotropy`` = Anisotropy;
- ``closure/bssrdf.h`` ``bssrdf_setup``: anisotropy clamped to [0, 0.9], IOR to [1.01, 3.8]; a
  channel with ``radius < BSSRDF_MIN_RADIUS`` becomes a diffuse BSDF (refused here);
  ``bssrdf_setup_radius`` scales the radius by ``0.25 / pi`` (the mean free path ``d``);
- ``integrator/subsurface_random_walk.h`` ``subsurface_random_walk_remap`` (Chiang, Kutz & Burley
  2016, the fit of the single-scattering albedo alpha to the surface albedo A = Color):
  ``alpha = (1 - A^0.25) a atan(b A)^c + A^0.25 d' atan(e A)^f`` with a..f polynomials in g,
  clamped to [0, 0.999999], and ``sigma_t = 1 / (max(d, 1e-16) (1 - g))``;
- ``subsurface_random_walk_coefficients``: an alpha below 0.2 is raised to 0.2 and the throughput
  scaled by alpha / 0.2 (no homogeneous medium: refused here).

The boundary (``integrator/subsurface.h``): the camera ray enters by refraction through a GGX
microfacet normal of that alpha and IOR (``subsurface_entry_bounce``, direction only, weight 1), the
walk ends where it first meets the surface, and the exit point carries a white diffuse BSDF
(``subsurface_shader_data_setup``): no Fresnel, no internal reflection, a Lambertian exit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bssrdf_api.errors import InputError

PREFIX = "cycles-random-walk:"
RADIUS_TO_MFP = 0.25 / math.pi   # closure/bssrdf.h bssrdf_setup_radius
BSSRDF_MIN_RADIUS = 1e-8          # kernel/types.h
BSSRDF_MAX_BOUNCES = 256          # kernel/types.h: a walk that has not left after this many flights is lost
IOR_RANGE = (1.01, 3.8)           # bssrdf_setup
ANISOTROPY_RANGE = (0.0, 0.9)     # bssrdf_setup
MIN_ALPHA = 0.2                   # subsurface_random_walk_coefficients
MAX_ALPHA = 0.999999              # subsurface_random_walk_remap
# The node's defaults, read from bpy 5.0.1 (ShaderNodeSubsurfaceScattering, falloff RANDOM_WALK)
NODE_DEFAULTS = {"color": "0.8", "radius": "1:0.2:0.1", "scale": "0.05", "ior": "1.4", "roughness": "1",
                 "anisotropy": "0"}

# subsurface_random_walk_remap's fit: polynomial coefficients in g (g^0 .. g^7)
_A = (1.8260523782, -1.28451056436, -1.79904629312, 9.19393289202, -22.8215585862, 32.0234874259,
      -23.6264803333, 7.21067002658)
_B_EXP = (0.0, 31.1491581433, -201.847017512, 841.576016723, -2018.09288505, 2731.71560286,
          -1935.41424244, 559.009054474)
_C = (1.09686102424, -0.394704063468, 1.05258115941, -8.83963712726, 28.8643230661, -46.8802913581,
      38.5402837518, -12.7181042538)
_D = (0.496310210422, 0.360146581622, -2.15139309747, 17.8896899217, -55.2984010333, 82.065982243,
      -58.5106008578, 15.8478295021)
_E_EXP = (0.0, 76.7316253952, -594.356773233, 2448.8834203, -5576.68528998, 7116.60171912,
          -4763.54467887, 1303.5318055)
_F = (2.40602999408, -2.51814844609, 9.18494908356, -79.2191708682, 259.082868209, -403.613804597,
      302.85712436, -87.4370473567)


def _poly(coefficients, g: float) -> float:
    return sum(c * g**i for i, c in enumerate(coefficients))


def single_scattering_albedo(color, g: float) -> np.ndarray:
    """``subsurface_random_walk_remap``'s alpha for surface albedo `color` (per channel) and anisotropy `g`."""
    a = np.asarray(color, dtype=np.float64)
    big_a, big_c, big_d, big_f = (_poly(p, g) for p in (_A, _C, _D, _F))
    big_b = 4.98511194385 + 0.127355959438 * math.exp(_poly(_B_EXP, g))
    big_e = 4.23190299701 + 0.00310603949088 * math.exp(_poly(_E_EXP, g))
    blend = a**0.25
    alpha = (1 - blend) * big_a * np.arctan(big_b * a) ** big_c + blend * big_d * np.arctan(big_e * a) ** big_f
    return np.clip(alpha, 0.0, MAX_ALPHA)


@dataclass(frozen=True)
class RandomWalkNode:
    """The node's inputs as Cycles uses them (IOR, Roughness and Anisotropy after Cycles' clamps)."""

    color: tuple[float, float, float]
    radius: tuple[float, float, float]
    scale: float
    ior: float
    roughness: float
    anisotropy: float

    @property
    def spec(self) -> str:
        """Canonical spec string (parses back to the same node)."""
        def rgb(v):
            return repr(v[0]) if len(set(v)) == 1 else ":".join(map(repr, v))
        return (f"{PREFIX}color={rgb(self.color)},radius={rgb(self.radius)},scale={self.scale!r},"
                f"ior={self.ior!r},roughness={self.roughness!r},anisotropy={self.anisotropy!r}")

    def mean_free_path(self) -> np.ndarray:
        """``d = Radius * Scale / (4 pi)`` per channel (mm)."""
        return np.array(self.radius) * self.scale * RADIUS_TO_MFP

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The medium Cycles walks in: sigma_t (1/mm), single-scattering albedo per channel, HG g."""
        g = self.anisotropy
        sigma_t = 1.0 / (np.maximum(self.mean_free_path(), 1e-16) * (1.0 - g))
        return sigma_t, single_scattering_albedo(self.color, g), g


def parse_random_walk(text: str, where: str = "--medium") -> RandomWalkNode:
    """``cycles-random-walk:KEY=VALUE,...`` (`NODE_DEFAULTS`' keys; an input left out takes the node's
    default, as an untouched socket does in Blender); raises `InputError`."""
    if not text.startswith(PREFIX):
        raise InputError(where, f"{text!r} is not "
                                f"{PREFIX}color=R:G:B,radius=R:G:B,scale=S,ior=I,roughness=A,anisotropy=G")
    fields, given = dict(NODE_DEFAULTS), set()
    body = text[len(PREFIX):]
    for part in body.split(",") if body else ():
        key, eq, value = part.partition("=")
        key = key.strip()
        if not eq or key not in NODE_DEFAULTS:
            raise InputError(where, f"{part!r} in {text!r} is not KEY=VALUE with a key of {', '.join(NODE_DEFAULTS)}")
        if key in given:
            raise InputError(f"{where} {key}", "is given twice")
        fields[key] = value.strip()
        given.add(key)
    color = _numbers(fields["color"], f"{where} color", 3)
    radius = _numbers(fields["radius"], f"{where} radius", 3)
    scale, ior, roughness, anisotropy = (_numbers(fields[k], f"{where} {k}", 1)[0]
                                         for k in ("scale", "ior", "roughness", "anisotropy"))
    if any(not 0.0 <= c <= 1.0 for c in color):
        raise InputError(f"{where} color", f"must lie in [0, 1] (the remap's fit), got {list(color)}")
    if scale < 0 or any(r < 0 for r in radius):
        raise InputError(f"{where} radius", f"radius and scale must be >= 0, got {list(radius)} x {scale}")
    small = [c for c, r in zip("RGB", radius) if r * scale < BSSRDF_MIN_RADIUS]
    if small:
        raise InputError(f"{where} radius", f"radius x scale below {BSSRDF_MIN_RADIUS:g} in {''.join(small)}: "
                         "Cycles renders such a channel as a diffuse BSDF, no medium")
    if ior <= 0:
        raise InputError(f"{where} ior", f"must be > 0, got {ior}")
    g = min(max(anisotropy, ANISOTROPY_RANGE[0]), ANISOTROPY_RANGE[1])
    node = RandomWalkNode(color, radius, scale, min(max(ior, IOR_RANGE[0]), IOR_RANGE[1]),
                          min(max(roughness, 0.0), 1.0), g)
    alpha = node.coefficients()[1]
    if np.any(alpha < MIN_ALPHA):
        raise InputError(f"{where} color", f"gives single-scattering albedo {alpha.round(4).tolist()}: below "
                         f"{MIN_ALPHA} Cycles raises it and scales the throughput, which no medium expresses")
    return node


def _numbers(text: str, field: str, channels: int) -> tuple[float, ...]:
    parts = text.split(":")
    if len(parts) == 1:
        parts = parts * channels
    if len(parts) != channels:
        raise InputError(field, f"must be {'R:G:B or one number' if channels == 3 else 'one number'}, got {text!r}")
    try:
        out = tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(field, f"must be numbers, got {text!r}") from None
    if not all(math.isfinite(x) for x in out):
        raise InputError(field, f"must be finite, got {text!r}")
    return out
