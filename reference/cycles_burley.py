"""Blender's Subsurface Scattering node, method BURLEY, as SPEC §2 lobes (docs/cycles.md).

``cycles-burley:color=R:G:B,radius=R:G:B,scale=S`` means what the node with those inputs renders in
Cycles 5.0 (blender/cycles, read at 97dbe6f; the bpy 5.0.1 build confirms it, tests/test_cycles_profile.py):

- ``svm/closure.h`` (``CLOSURE_BSSRDF_BURLEY_ID``): ``radius = max(Radius * Scale, 0)``, the closure
  weight and ``albedo`` are ``Color``;
- ``closure/bssrdf.h`` ``bssrdf_setup``: a channel whose radius is below ``BSSRDF_MIN_RADIUS`` (1e-8)
  becomes a diffuse BSDF (refused here: no profile expresses it); ``bssrdf_setup_radius`` scales
  the radius by ``0.25 / pi``, which is Burley's ``d`` (``bssrdf_burley_setup``, the albedo fit
  ``d = l / (1.9 - A + 3.5 (A - 0.8)^2)`` of Christensen & Burley 2015 eq. 6, is no longer called);
- ``bssrdf_burley_eval``: ``(e^{-r/d} + e^{-r/3d}) / (4 d)`` for ``r < 16 d``, which is
  ``2 pi r R(r)`` of SPEC §2's Burley lobe, the radial density; ``bssrdf_burley_pdf`` divides it by
  ``BURLEY_TRUNCATE_CDF = F(16 d)``, and the disk sample's radius is drawn from that truncated
  density, so the estimate's expectation is the profile renormalised to the truncated disk:
  ``R_c(r) = Color_c R_{d_c}(r) 1[r < 16 d_c] / F(16 d_c)``;
- the exit point carries a white diffuse BSDF (``integrator/subsurface.h``
  ``subsurface_shader_data_setup``), so Cycles' pixel is ``L_c(P) / pi`` (SPEC §1).

One lobe per distinct ``d``, holding the weights of the channels that have it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bssrdf_api.errors import InputError
from reference.lobes import BURLEY_RM_FACTOR, BurleyLobe

BSSRDF_MIN_RADIUS = 1e-8  # kernel/types.h: below, Cycles renders the channel as a diffuse BSDF
RADIUS_TO_D = 0.25 / math.pi  # closure/bssrdf.h bssrdf_setup_radius
# The Subsurface Scattering node's defaults, read from bpy 5.0.1 (ShaderNodeSubsurfaceScattering's inputs)
NODE_DEFAULTS = {"color": "0.8", "radius": "1:0.2:0.1", "scale": "0.05"}


def truncated_mass() -> float:
    """F(16 d) = 1 - e^{-16}/4 - 3 e^{-16/3}/4, Cycles' ``BURLEY_TRUNCATE_CDF`` (0.9963790093708328)."""
    return 1.0 - 0.25 * math.exp(-BURLEY_RM_FACTOR) - 0.75 * math.exp(-BURLEY_RM_FACTOR / 3.0)


@dataclass(frozen=True)
class CyclesNode:
    """The node's inputs: Color, Radius (per channel) and Scale."""

    color: tuple[float, float, float]
    radius: tuple[float, float, float]
    scale: float

    def d(self) -> np.ndarray:
        """Burley's d per channel: ``Radius * Scale / (4 pi)``."""
        return np.array(self.radius) * self.scale * RADIUS_TO_D

    def lobes(self) -> tuple[tuple, np.ndarray]:
        """SPEC §2 lobes and weights (K, 3): one Burley lobe per distinct d, weight Color / F(16 d)."""
        d = self.d()
        lobes, weights = [], []
        for value in dict.fromkeys(d.tolist()):
            lobes.append(BurleyLobe(value))
            weights.append(np.where(d == value, np.array(self.color) / truncated_mass(), 0.0))
        return tuple(lobes), np.array(weights)


def parse_cycles_node(text: str, args: str) -> CyclesNode:
    """``color=R:G:B,radius=R:G:B,scale=S`` (a single number for a grey colour or radius); an input left
    out takes the node's default (`NODE_DEFAULTS`), as an untouched socket does in Blender."""
    fields = dict(NODE_DEFAULTS)
    given = set()
    for part in args.split(",") if args else ():
        key, eq, value = part.partition("=")
        if not eq or key not in NODE_DEFAULTS or key in given:
            raise InputError("--profile", f"{text!r}: expected cycles-burley:color=R:G:B,radius=R:G:B,scale=S")
        fields[key] = value
        given.add(key)
    color = _rgb(fields["color"], f"--profile {text}: color", minimum=0.0)
    radius = _rgb(fields["radius"], f"--profile {text}: radius", minimum=0.0)
    scale = _rgb(fields["scale"], f"--profile {text}: scale", minimum=0.0, channels=1)[0]
    if not any(c > 0 for c in color):
        raise InputError(f"--profile {text}: color", "is black in every channel: nothing to render")
    small = [c for c, r in zip("RGB", radius) if r * scale < BSSRDF_MIN_RADIUS]
    if small:
        raise InputError(f"--profile {text}: radius", f"radius x scale below {BSSRDF_MIN_RADIUS:g} in {''.join(small)}: "
                         "Cycles renders such a channel as a diffuse BSDF, which no profile expresses")
    return CyclesNode(color, radius, scale)


def _rgb(text: str, field: str, minimum: float, channels: int = 3) -> tuple[float, ...]:
    parts = text.split(":")
    if len(parts) == 1:
        parts = parts * channels
    if len(parts) != channels:
        raise InputError(field, f"must be {'R:G:B or one number' if channels == 3 else 'one number'}, got {text!r}")
    out = []
    for p in parts:
        try:
            x = float(p)
        except ValueError:
            raise InputError(field, f"must be numbers, got {text!r}") from None
        if not math.isfinite(x) or x < minimum:
            raise InputError(field, f"must be finite and >= {minimum:g}, got {text!r}")
        out.append(x)
    return tuple(out)
