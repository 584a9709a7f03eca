"""The exact sum over every point within Rm: L_c(P) = sum_{|x_i - P| < Rm} R_c(|x_i - P|) E_c(x_i) A_i.

The points within Rm of each shading point come from a KD-tree range query
(`scipy.spatial.cKDTree.query_ball_point`); the profile `R_c` is SPEC §2's truncated sum of
lobes (`reference.profile.Profile.Rd`), so a point beyond its lobe's Rm_k adds nothing.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from reference.profile import Profile
from impl_pointcloud.points import PointSet

PAIRS = 1 << 21  # (shading point, point) pairs evaluated at once


def kd_tree(points: PointSet) -> cKDTree:
    return cKDTree(points.position)


def tree_bytes(tree: cKDTree) -> int:
    """The KD-tree's own arrays (its copy of the positions and its index permutation); its nodes,
    about one per 16 points, are not exposed and not counted."""
    return int(tree.data.nbytes + tree.indices.nbytes)


def exact_sum(points: PointSet, tree: cKDTree, profile: Profile, shading: np.ndarray) -> np.ndarray:
    """L_c at each shading point (m, 3) -> (m, 3)."""
    out = np.zeros((len(shading), 3))
    if len(points) == 0 or len(shading) == 0:
        return out
    power = points.power
    neighbours = tree.query_ball_point(shading, profile.rm_max)
    counts = np.fromiter((len(n) for n in neighbours), np.int64, len(shading))
    start = 0
    while start < len(shading):  # blocks of shading points with at most PAIRS pairs (at least one point)
        stop = start + max(1, int(np.searchsorted(np.cumsum(counts[start:]), PAIRS, side="right")))
        owner = np.repeat(np.arange(start, stop), counts[start:stop])
        if len(owner):
            idx = np.concatenate([np.asarray(neighbours[k], dtype=np.int64) for k in range(start, stop)])
            d = np.linalg.norm(points.position[idx] - shading[owner], axis=1)
            contribution = profile.Rd(d) * power[idx]
            for c in range(3):
                out[:, c] += np.bincount(owner, contribution[:, c], minlength=len(shading))
        start = stop
    return out
