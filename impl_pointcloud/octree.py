"""The octree of the point set (Jensen and Buhler 2002, the hierarchical evaluation).

Each node holds, for the points below it, the total area A_v = sum A_i, the total power
sum E_c(x_i) A_i (= E_v A_v with E_v the area-weighted mean irradiance), and the "centre of
illumination" P_v, the points' average position weighted by their power (by area where
they are unlit). A node with at most `LEAF` points is a leaf and keeps its points (pbrt-v2's
dipole integrator uses 8 too).

The tree is stored level by level as flat arrays: the nodes of level d are the occupied
cells of the root cube cut 2^d times per axis, sorted by Morton code, so the children of a
node are one contiguous run of the next level and a leaf's points one run of `order`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impl_pointcloud.points import PointSet

LEAF = 8
MAX_DEPTH = 20  # 3 x 20 bits of Morton code; a cell 1e-6 of the root: deeper only for coincident points


@dataclass(frozen=True, eq=False)
class Level:
    lo: np.ndarray        # (n, 3) the node's box
    hi: np.ndarray        # (n, 3)
    area: np.ndarray      # (n,)   A_v
    power: np.ndarray     # (n, 3) sum E_i A_i
    centre: np.ndarray    # (n, 3) P_v
    leaf: np.ndarray      # (n,)   bool
    first: np.ndarray     # (n,)   children: [first, last) of the next level; a leaf: its points in `order`
    last: np.ndarray      # (n,)


@dataclass(frozen=True, eq=False)
class Octree:
    levels: list
    order: np.ndarray     # point indices, grouped by leaf

    @property
    def nbytes(self) -> int:
        return int(self.order.nbytes + sum(a.nbytes for lv in self.levels for a in vars(lv).values()))


def _spread(x: np.ndarray) -> np.ndarray:
    """The bits of x (< 2^21) moved to every third position (Morton code, one axis)."""
    x = x.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def morton(cells: np.ndarray) -> np.ndarray:
    """Morton codes of integer cell coordinates (n, 3)."""
    return (_spread(cells[:, 0]) << np.uint64(2)) | (_spread(cells[:, 1]) << np.uint64(1)) | _spread(cells[:, 2])


def build_octree(points: PointSet) -> Octree:
    """The octree of `points` (at least one)."""
    x, area, power = points.position, points.area, points.power
    weight = power.sum(axis=1)
    weight = np.where(weight > 0, weight, 0.0)
    root_lo = x.min(axis=0)
    size = max(float(np.ptp(x, axis=0).max()), 1e-12) * (1 + 1e-9)
    active = np.arange(len(area))
    levels, runs = [], []
    parents_prev = None
    for depth in range(MAX_DEPTH + 1):
        cell_size = size / 2**depth
        cells = np.minimum(((x[active] - root_lo) / cell_size).astype(np.int64), 2**depth - 1)
        codes = morton(cells)
        keys, inverse, count = np.unique(codes, return_inverse=True, return_counts=True)
        n = len(keys)
        node_area = np.bincount(inverse, area[active], n)
        node_power = np.stack([np.bincount(inverse, power[active, c], n) for c in range(3)], axis=1)
        w = weight[active]
        wsum = np.bincount(inverse, w, n)
        use_w = wsum > 0  # a node with no lit point: its points' area-weighted centre
        centre = np.stack([np.where(use_w, np.bincount(inverse, w * x[active, c], n) / np.where(use_w, wsum, 1),
                                    np.bincount(inverse, area[active] * x[active, c], n) / node_area) for c in range(3)], axis=1)
        first_cell = cells[np.unique(inverse, return_index=True)[1]]
        lo = root_lo + first_cell * cell_size
        leaf = (count <= LEAF) | (depth == MAX_DEPTH)
        first, last = np.zeros(n, np.int64), np.zeros(n, np.int64)
        in_leaf = leaf[inverse]
        leaf_points = active[in_leaf]
        leaf_owner = inverse[in_leaf]
        sort = np.argsort(leaf_owner, kind="stable")
        base = sum(len(r) for r in runs)
        starts = np.searchsorted(leaf_owner[sort], np.arange(n), "left")
        ends = np.searchsorted(leaf_owner[sort], np.arange(n), "right")
        first[leaf], last[leaf] = base + starts[leaf], base + ends[leaf]
        runs.append(leaf_points[sort])
        if parents_prev is not None:  # link the previous level's inner nodes to their children here
            prev_keys, prev = parents_prev
            parent_codes = keys >> np.uint64(3)
            inner = ~prev.leaf
            prev.first[inner] = np.searchsorted(parent_codes, prev_keys[inner], "left")
            prev.last[inner] = np.searchsorted(parent_codes, prev_keys[inner], "right")
        level = Level(lo, lo + cell_size, node_area, node_power, centre, leaf, first, last)
        levels.append(level)
        parents_prev = (keys, level)
        active = active[~in_leaf]
        if not len(active):
            break
    return Octree(levels, np.concatenate(runs))
