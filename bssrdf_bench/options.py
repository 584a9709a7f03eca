"""Command-line options shared by several commands, and their parsing into objects."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from reference.strategy import AXIS_PMFS, HIT_MODES, LOBE_MODES, PEERS, UNIFORM_DISK, Strategy
from bssrdf_api.errors import InputError


DEFAULT_STORE = "results/bssrdf.sqlite"


def add_store(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--store", default=DEFAULT_STORE, help=f"SQLite results store (default {DEFAULT_STORE})")


def add_scene_profile(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True, help="built-in scene name or TOML scene file")
    parser.add_argument("--profile", default="gaussian:v=0.01",
                        help="gaussian:v=V | cubic:R=R | burley:d=D | skin | profile TOML (default: %(default)s)")


def add_strategy(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--axis", default="mis-uniform", help=f"{' | '.join(AXIS_PMFS)} (default: %(default)s)")
    parser.add_argument("--lobe", default="mis", help=f"{' | '.join(LOBE_MODES)} (default: %(default)s)")
    parser.add_argument("--hits", default="all", help=f"{' | '.join(HIT_MODES)} (default: %(default)s)")
    parser.add_argument("--strategy", default=None,
                        help=f"{UNIFORM_DISK} (the baseline) or a peer: {' | '.join(PEERS)}")


def add_sampling(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spp", type=int, default=1024, help="samples per point or pixel (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")


def add_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="an implementation parameter, e.g. --param spacing=0.03 --param epsilon=0.05 for "
                             "point-cloud (docs/point-clouds.md); repeatable")


def params_from(args, impl_name: str, impl) -> dict:
    """The ``--param NAME=VALUE`` options as {name: number}, checked by the implementation."""
    out = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise InputError("--param", f"must be NAME=NUMBER, got {item!r}")
    if out and not hasattr(impl, "check_params"):
        raise InputError("--param", f"implementation {impl_name!r} takes no parameters")
    if out:
        impl.check_params(out)
    return out


def strategy_from(args) -> Strategy:
    if args.strategy is None:
        return Strategy(args.axis, args.lobe, args.hits)
    return Strategy.parse(args.strategy)


def point_from(text: str) -> np.ndarray:
    parts = text.split(",")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not np.all(np.isfinite(values)):
        raise InputError("--at", f"must be X,Y,Z (three finite numbers), got {text!r}")
    return np.array(values)


def spp_from(args) -> int:
    """At least 2 samples: the standard error comes from the sample variance."""
    if args.spp < 2:
        raise InputError("--spp", f"must be >= 2 (the variance is estimated from the samples), got {args.spp}")
    if args.seed < 0:
        raise InputError("--seed", f"must be >= 0, got {args.seed}")
    return args.spp


def existing_path(field: str, path, kind: str = "file") -> Path:
    """`path` as given, refused in one line (`InputError`) unless it names an existing ``file`` or
    ``folder``: a path option that names nothing is an error, never an empty result."""
    p = Path(path)
    if not p.exists():
        raise InputError(field, f"{path}: no such {kind}")
    if (kind == "folder") != p.is_dir():
        raise InputError(field, f"{path} is {'a file' if kind == 'folder' else 'a folder'}, not a {kind}")
    return p


def existing_parent(field: str, path) -> Path:
    """`path` to be written, refused unless its parent folder exists (a typo in a folder name must not
    create a tree of folders)."""
    p = Path(path)
    if not p.absolute().parent.is_dir():
        raise InputError(field, f"{p.absolute().parent} does not exist (the folder of {path}); create it first")
    return p
