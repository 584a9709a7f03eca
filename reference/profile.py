"""Profiles: sums of lobes with per-channel weights (SPEC §2).

    R_c(d) = sum_k w[k, c] R_k(d) 1[d < Rm_k]

A profile is given as a spec string (``gaussian:v=0.01``, ``skin``,
``cubic:R=0.3``, ``burley:d=0.02``; ``gaussian:v=0.01,rm_k=8`` truncates at
sqrt(8 v) instead of SPEC §2's sqrt(12.46 v); ``cycles-burley:color=R:G:B,radius=R:G:B,scale=S``,
Blender's Subsurface Scattering node, `reference.cycles_burley`) or as a TOML file of lobes
(a Gaussian lobe may set ``rm_k``)::

    name = "fitted"
    [[lobes]]
    type = "gaussian"        # gaussian (v) | cubic (R) | burley (d)
    v = 0.0064
    weights = [0.233, 0.455, 0.649]
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reference.cycles_burley import CyclesNode, parse_cycles_node
from reference.lobes import BurleyLobe, CubicLobe, GaussianLobe
from bssrdf_api.errors import InputError

CHANNELS = 3

# d'Eon & Luebke, "Advanced Techniques for Realistic Real-Time Skin Rendering",
# GPU Gems 3 ch. 14, Table 14-1: variances in mm^2, weights per RGB channel.
SKIN_VARIANCES = (0.0064, 0.0484, 0.187, 0.567, 1.99, 7.41)
SKIN_WEIGHTS = (
    (0.233, 0.455, 0.649),
    (0.100, 0.336, 0.344),
    (0.118, 0.198, 0.000),
    (0.113, 0.007, 0.007),
    (0.358, 0.004, 0.000),
    (0.078, 0.000, 0.000),
)

_LOBE_TYPES = {"gaussian": (GaussianLobe, "v"), "cubic": (CubicLobe, "R"), "burley": (BurleyLobe, "d")}


@dataclass(frozen=True, eq=False)
class Profile:
    """A list of lobes and their weights ``w[k, c] >= 0`` (shape K x 3)."""

    name: str
    lobes: tuple
    weights: np.ndarray
    cycles: "CyclesNode | None" = None  # the Blender node it was given as (reference.cycles_burley)

    @property
    def rm(self) -> np.ndarray:
        """Truncation radius of every lobe, shape (K,)."""
        return np.array([lobe.rm for lobe in self.lobes])

    @property
    def rm_max(self) -> float:
        return float(np.max(self.rm))

    @property
    def lobe_pmf(self) -> np.ndarray:
        """q_k = (1/C) sum_c w[k, c] / sum_j w[j, c] over channels with weight (SPEC §3)."""
        totals = self.weights.sum(axis=0)
        used = totals > 0
        return (self.weights[:, used] / totals[used]).sum(axis=1) / used.sum()

    @property
    def spec(self) -> str:
        """A canonical text that identifies the profile (for result metadata)."""
        parts = [f"{lobe.spec}@{','.join(repr(float(w)) for w in row)}"
                 for lobe, row in zip(self.lobes, self.weights)]
        return ";".join(parts)

    def lobe_values(self, d) -> np.ndarray:
        """R_k(d) 1[d < Rm_k] for every lobe: shape d.shape + (K,)."""
        d = np.asarray(d, dtype=np.float64)
        return np.stack([np.where(d < lobe.rm, lobe.R(d), 0.0) for lobe in self.lobes], axis=-1)

    def Rd(self, d) -> np.ndarray:
        """R_c(d) for every channel: shape d.shape + (3,)."""
        return self.lobe_values(d) @ self.weights


def parse_profile(spec: str | Path) -> Profile:
    """Build a profile from a spec string or a TOML file (raises `InputError`)."""
    text = str(spec)
    if text == "skin":
        return Profile("skin", tuple(GaussianLobe(v) for v in SKIN_VARIANCES), np.array(SKIN_WEIGHTS))
    kind, sep, args = text.partition(":")
    if sep and kind == "cycles-burley":
        node = parse_cycles_node(text, args)
        lobes, weights = node.lobes()
        return Profile(text, lobes, weights, node)
    if sep and kind in _LOBE_TYPES:
        cls, key = _LOBE_TYPES[kind]
        first, _, option = args.partition(",")
        name, eq, value = first.partition("=")
        if name != key or not eq:
            raise InputError("--profile", f"{text!r}: expected {kind}:{key}=VALUE")
        options = {}
        if option:
            option_name, eq, option_value = option.partition("=")
            if kind != "gaussian" or option_name != "rm_k" or not eq:
                raise InputError("--profile", f"{text!r}: the only option is gaussian:v=V,rm_k=K "
                                              "(the truncation multiplier)")
            options["rm_k"] = _positive(option_value, "--profile gaussian:rm_k")
        lobe = cls(_positive(value, f"--profile {kind}:{key}"), **options)
        return Profile(text, (lobe,), np.ones((1, CHANNELS)))
    path = Path(text)
    if path.suffix == ".toml" or path.is_file():
        return load_profile_file(path)
    raise InputError("--profile", f"unknown profile {text!r} (gaussian:v=V, cubic:R=R, burley:d=D, skin, "
                                  "cycles-burley:color=R:G:B,radius=R:G:B,scale=S, or a .toml file)")


def load_profile_file(path: Path) -> Profile:
    where = f"profile {path}"
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("--profile", f"no such file {str(path)!r}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(where, f"cannot be read as TOML ({exc})") from None
    lobes_data = data.get("lobes")
    if not isinstance(lobes_data, list) or not lobes_data:
        raise InputError(f"{where}: lobes", "needs at least one [[lobes]] table")
    lobes, weights = [], []
    for i, t in enumerate(lobes_data):
        field = f"{where}: lobes[{i}]"
        if not isinstance(t, dict) or t.get("type") not in _LOBE_TYPES:
            raise InputError(f"{field}.type", f"must be one of {', '.join(_LOBE_TYPES)}")
        cls, key = _LOBE_TYPES[t["type"]]
        options = {"rm_k"} if t["type"] == "gaussian" else set()
        extra = set(t) - {"type", key, "weights"} - options
        if extra:
            raise InputError(f"{field}.{sorted(extra)[0]}", f"unknown field for a {t['type']} lobe")
        lobes.append(cls(_positive(t.get(key), f"{field}.{key}"),
                         **{o: _positive(t[o], f"{field}.{o}") for o in options if o in t}))
        weights.append(_weights(t.get("weights"), f"{field}.weights"))
    w = np.array(weights)
    if not np.any(w > 0):
        raise InputError(f"{where}: lobes", "every weight is zero")
    return Profile(str(data.get("name", path.stem)), tuple(lobes), w)


def _positive(value, field: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"must be a number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise InputError(field, f"must be a finite number > 0, got {value!r}")
    return x


def _weights(value, field: str) -> list[float]:
    if not isinstance(value, list) or len(value) != CHANNELS:
        raise InputError(field, f"must be {CHANNELS} numbers (one per channel), got {value!r}")
    out = []
    for x in value:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise InputError(field, f"must be finite and >= 0, got {value!r}")
        out.append(float(x))
    return out
