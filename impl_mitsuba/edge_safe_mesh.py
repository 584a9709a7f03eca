"""A mesh object for Mitsuba with no crack on its shared edges: every face twice, once as it is and
once grown in its own plane past its edges.

Mitsuba's triangle test (Embree, not robust) is not watertight: a ray exactly through the edge two
triangles share can miss both and lose its path (issue 12; `impl_mitsuba.box_mesh` lays a box's
faces down three ways for the same reason). A general mesh has no second triangulation to lay
down, so each face gets a coplanar copy scaled about its centroid until each of its edges lies
`FIN` times the mesh's extent outside the original's (at most by `MAX_GROWTH` of its size): a ray
through a shared edge lies inside the grown copies of both faces. A second crossing of a coplanar
copy is harmless with the index-matched (``null``) boundary: volpath sets the medium to
``target_medium(d)`` at each crossing, so entering twice is entering once. The grown rims stand out
of a curved surface by about FIN times the extent times the angle between neighbouring faces:
a share of the rays of order FIN, far below any ground truth's noise.
"""

from __future__ import annotations

import numpy as np

FIN = 1e-6  # how far each grown edge lies past the original's, relative to the mesh's extent
MAX_GROWTH = 1e-2  # the largest scale factor - 1 of a copy (slivers grow less)


def edge_safe_arrays(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V + 3F, 3) and triangles (2F, 3): the mesh's own, then each face's grown copy."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]
    centroid = tri.mean(axis=1, keepdims=True)
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    longest = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2).max(axis=1)
    extent = float(np.max(v.max(axis=0) - v.min(axis=0)))
    # the centroid lies (2 A / |e|) / 3 = area2 / (3 |e|) from edge e: scaling by 1 + g moves that edge by g times it
    growth = np.minimum(FIN * extent * 3.0 * longest / area2, MAX_GROWTH)
    grown = centroid + (tri - centroid) * (1.0 + growth)[:, None, None]
    copies = len(v) + np.arange(3 * len(f)).reshape(-1, 3)
    return np.concatenate([v, grown.reshape(-1, 3)]), np.concatenate([f, copies])
