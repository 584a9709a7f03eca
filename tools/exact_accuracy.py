"""Measure the quadrature error of the exact values: ``python -m tools.exact_accuracy``.

For every built-in scene and profile, a random subset of the camera's
shading points is integrated with the image rule, the value rule and a much
finer reference rule (40 points x 61 graded pieces per sub-interval); the
table gives the largest relative difference to the reference, over the
pixels and channels with a non-zero value, and the time of the whole
`exact_image`. docs/exact.md quotes its output.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from reference.exact.value import IMAGE_RULE, VALUE_RULE, exact_image, exact_points, on_surface
from reference.profile import parse_profile
from reference.render import primary_hits
from bssrdf_api.scene import BUILTIN_SCENES, load_scene

REFERENCE_RULE = (40, 60)
PROFILES = ("gaussian:v=0.01", "skin", "cubic:R=0.3", "burley:d=0.02")


def max_relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    """Largest |value - reference| / |reference| where reference != 0 (inf if a zero is missed)."""
    nonzero = reference != 0
    if np.any(value[~nonzero] != 0):
        return float("inf")
    return float(np.max(np.abs(value - reference)[nonzero] / np.abs(reference[nonzero]), initial=0.0))


def measure(scene_name: str, spec: str, pixels: int, seed: int = 0) -> dict:
    """Errors of the image and value rules at `pixels` random shading points, and the image time."""
    scene, profile = load_scene(scene_name), parse_profile(spec)
    start = time.perf_counter()
    exact_image(scene, profile)
    seconds = time.perf_counter() - start
    points, normals, mask = primary_hits(scene)
    p = on_surface(scene.object, points[mask], normals[mask])
    p = p[np.random.default_rng(seed).choice(len(p), size=min(pixels, len(p)), replace=False)]
    reference = exact_points(scene, profile, p, REFERENCE_RULE)
    return {"scene": scene_name, "profile": spec, "image_seconds": seconds,
            "image_error": max_relative_error(exact_points(scene, profile, p, IMAGE_RULE), reference),
            "value_error": max_relative_error(exact_points(scene, profile, p, VALUE_RULE), reference)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pixels", type=int, default=300, help="shading points per scene and profile")
    args = parser.parse_args(argv)
    print(f"{'scene':<11} {'profile':<16} {'image s':>8} {'image rule':>11} {'value rule':>11}")
    for name in BUILTIN_SCENES:
        for spec in PROFILES:
            row = measure(name, spec, args.pixels)
            print(f"{name:<11} {spec:<16} {row['image_seconds']:8.2f} {row['image_error']:11.1e} "
                  f"{row['value_error']:11.1e}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
