"""The bias the sphere's tessellation causes, measured against the exact value (SPEC §5).

At the default chord error (2e-5 R) the bias is far below any Monte Carlo
resolution, so it is measured on coarse geodesic spheres, where it is
resolved, and extrapolated with its order: the mesh differs from the sphere
by O(chord error), so bias / chord error tends to a constant. Run as

    python -m tools.tessellation_bias [--spp N]

to print one line per subdivision: n, chord error, relative bias +- its
standard error, and bias / chord error.
"""

from __future__ import annotations

import argparse

import numpy as np

from impl_numpy.context import EmbreeContext
from impl_numpy.embree_scene import build_ray_scene
from impl_numpy.estimator import sample_values
from impl_numpy.probes import shading_frames
from impl_numpy.tessellation import chord_tolerance, geodesic_sphere_mesh, sphere_mesh
from reference.exact import exact_value
from reference.profile import parse_profile
from bssrdf_api.rng import rng_for
from reference.strategy import Strategy
from reference.surface import surface_normal
from bssrdf_api.scene import load_scene

CHUNK = 1 << 16


def estimate_on_mesh(scene, profile, strategy, point, mesh, spp, seed) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error of `spp` samples at `point` with the object meshed as `mesh`."""
    ray_scene = build_ray_scene([mesh], mesh.solid.center)
    ctx = EmbreeContext(scene, profile, mesh, ray_scene, ray_scene, None)
    frame = shading_frames(surface_normal(scene.object, point)[None])
    values = []
    for i, done in enumerate(range(0, spp, CHUNK)):
        n = min(CHUNK, spp - done)
        rng = rng_for(seed, "tessellation-bias", i)
        values.append(sample_values(ctx, strategy, np.tile(point, (n, 1)), np.tile(frame, (n, 1, 1)), rng).values)
    values = np.concatenate(values)
    return values.mean(axis=0), values.std(axis=0, ddof=1) / np.sqrt(spp)


def measure(scene, profile, strategy, point, levels, spp, seed=0) -> list[dict]:
    """Relative bias against the exact value for geodesic spheres split n x n, n in `levels`."""
    exact = exact_value(scene, profile, point)
    rows = []
    for n in levels:
        mesh = geodesic_sphere_mesh(scene.object, n)
        mean, stderr = estimate_on_mesh(scene, profile, strategy, point, mesh, spp, seed)
        rel = (mean - exact) / exact
        rows.append({"n": n, "triangles": len(mesh.faces), "chord_error": mesh.chord_error,
                     "relative_bias": float(rel[0]), "relative_stderr": float(stderr[0] / exact[0]),
                     "bias_per_chord_error": float(rel[0] / (mesh.chord_error / scene.object.radius))})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=1 << 21)
    parser.add_argument("--profile", default="gaussian:v=0.01")
    args = parser.parse_args()
    scene, profile = load_scene("sphere"), parse_profile(args.profile)
    default = sphere_mesh(scene.object, chord_tolerance(scene.object.radius, float(profile.rm.min())))
    print(f"default mesh: {len(default.faces)} triangles, chord error {default.chord_error:.3g} mm")
    strategy = Strategy("normal", "single", "uniform-one")  # the lowest variance on a smooth lit cap
    for point in (np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.0, 0.8])):
        for row in measure(scene, profile, strategy, point, (4, 8, 16, 32), args.spp):
            print(f"P={point.tolist()} n={row['n']:3d} eps={row['chord_error']:.3g} "
                  f"bias={row['relative_bias']:+.2e} +- {row['relative_stderr']:.1e} "
                  f"bias/eps={row['bias_per_chord_error']:+.3f}")


if __name__ == "__main__":
    main()
