"""Points spread evenly over a surface piece: stratified (jittered) sampling.

Each piece is cut into cells of area close to spacing², and each cell gets one point,
uniform over the cell (area measure), that stands for the cell's area A_i. Jensen and
Buhler (2002) spread the points with Turk's point repulsion; a stratified set is as even
(one point per cell of side ~spacing, no two closer than the jitter allows) and makes the
sum sum_i f(x_i) A_i an unbiased estimate of the integral of f over the piece, with an
error that has a closed form for smooth f (docs/point-clouds.md): on a plane the
relative RMS error of a Gaussian of variance v is (spacing² / v) / sqrt(24 π).

A mesh's triangles are stratified along a Morton curve (`impl_pointcloud.stratify_mesh`).
`piece_count` gives the number of points before anything is allocated.
"""

from __future__ import annotations

import numpy as np

from impl_pointcloud.stratify_mesh import mesh_count, stratify_mesh
from impl_pointcloud.surface import Parallelogram, SphereSurface, TriangleSurface


def _grid(piece: Parallelogram, spacing: float) -> tuple[int, int]:
    nu = max(1, round(float(np.linalg.norm(piece.u)) / spacing))
    nv = max(1, round(float(np.linalg.norm(piece.v)) / spacing))
    return nu, nv


def _rows(piece: SphereSurface, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Bands of equal polar angle (side ~spacing) and the cells per band (area ~spacing² each):
    the band edges' z / R, and the cells in each band."""
    rows = max(1, round(np.pi * piece.radius / spacing))
    z = np.cos(np.linspace(0.0, np.pi, rows + 1))
    band = 2 * np.pi * piece.radius**2 * (z[:-1] - z[1:])
    return z, np.maximum(1, np.rint(band / spacing**2)).astype(np.int64)


def piece_count(piece, spacing: float) -> int:
    """How many points `stratify` puts on `piece` at `spacing`."""
    if isinstance(piece, Parallelogram):
        nu, nv = _grid(piece, spacing)
        return nu * nv
    if isinstance(piece, TriangleSurface):
        return mesh_count(piece.area, spacing)
    return int(_rows(piece, spacing)[1].sum())


def stratify(piece, spacing: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (n, 3), outward normals (n, 3) and areas (n,) of one point per cell of `piece`."""
    if isinstance(piece, Parallelogram):
        nu, nv = _grid(piece, spacing)
        i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
        a = (i.ravel() + rng.random(nu * nv)) / nu
        b = (j.ravel() + rng.random(nu * nv)) / nv
        pos = piece.origin + a[:, None] * piece.u + b[:, None] * piece.v
        normal = np.broadcast_to(piece.normal, pos.shape).copy()
        return pos, normal, np.full(len(pos), piece.area / (nu * nv))
    if isinstance(piece, TriangleSurface):
        return stratify_mesh(piece.triangles, piece.normals, spacing, rng)
    z_edges, cells = _rows(piece, spacing)
    row = np.repeat(np.arange(len(cells)), cells)
    cell = np.arange(len(row)) - np.repeat(np.cumsum(cells) - cells, cells)
    # Archimedes: z uniform over a band is uniform in area, and so is phi over a cell's slice of it.
    z = z_edges[row + 1] + rng.random(len(row)) * (z_edges[row] - z_edges[row + 1])
    phi = 2 * np.pi * ((cell + rng.random(len(row))) / cells[row] + rng.random(len(cells))[row])
    ring = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    normal = np.stack([ring * np.cos(phi), ring * np.sin(phi), z], axis=1)
    band = 2 * np.pi * piece.radius**2 * (z_edges[:-1] - z_edges[1:])
    return piece.center + piece.radius * normal, normal, (band / cells)[row]
