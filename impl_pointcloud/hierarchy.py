"""The hierarchical sum (Jensen and Buhler 2002, the hierarchical evaluation).

From the root down, a node of area A_v whose centre of illumination P_v is seen from the
shading point x under the solid angle

    ΔΩ = A_v / |x - P_v|²   <  ε        (and x outside the node's box)

stands for all its points: it contributes R_c(|x - P_v|) sum_i E_c(x_i) A_i. Otherwise its
children are visited; a leaf that fails the test adds its points one by one. A node whose box
lies wholly beyond Rm adds nothing, exactly (SPEC §2's profile is truncated), and is skipped.
With ε = 0 no node stands for its points and the result is the exact sum.

The traversal runs for all shading points at once, level by level, on (shading point, node)
pairs.
"""

from __future__ import annotations

import numpy as np

from reference.profile import Profile
from impl_pointcloud.octree import Octree
from impl_pointcloud.points import PointSet


def _add(out: np.ndarray, owner: np.ndarray, values: np.ndarray) -> None:
    for c in range(3):
        out[:, c] += np.bincount(owner, values[:, c], minlength=len(out))


def hierarchical_sum(points: PointSet, tree: Octree, profile: Profile, shading: np.ndarray,
                     epsilon: float) -> tuple[np.ndarray, int]:
    """L_c at each shading point (m, 3) -> (m, 3), and how many nodes stood for their points."""
    out = np.zeros((len(shading), 3))
    if len(points) == 0 or len(shading) == 0:
        return out, 0
    power, rm = points.power, profile.rm_max
    owner, node = np.arange(len(shading)), np.zeros(len(shading), np.int64)
    accepted = 0
    for depth, level in enumerate(tree.levels):
        if not len(owner):
            break
        x = shading[owner]
        gap = np.maximum(np.maximum(level.lo[node] - x, x - level.hi[node]), 0.0)
        near = np.einsum("ij,ij->i", gap, gap) < rm * rm
        owner, node, x, gap = owner[near], node[near], x[near], gap[near]
        inside = ~gap.any(axis=1)
        d2 = np.einsum("ij,ij->i", x - level.centre[node], x - level.centre[node])
        stands = ~inside & (level.area[node] < epsilon * d2)
        _add(out, owner[stands], profile.Rd(np.sqrt(d2[stands])) * level.power[node[stands]])
        accepted += int(stands.sum())
        leaf = ~stands & level.leaf[node]
        if leaf.any():
            lo, hi = level.first[node[leaf]], level.last[node[leaf]]
            counts = hi - lo
            who = np.repeat(owner[leaf], counts)
            idx = tree.order[np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())]
            d = np.linalg.norm(points.position[idx] - shading[who], axis=1)
            _add(out, who, profile.Rd(d) * power[idx])
        inner = ~stands & ~level.leaf[node]
        lo, hi = level.first[node[inner]], level.last[node[inner]]
        counts = hi - lo
        owner = np.repeat(owner[inner], counts)
        node = np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
    return out, accepted
