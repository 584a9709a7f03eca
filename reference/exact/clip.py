"""Convex polygons in a plane: half-plane clipping and set difference.

A lit region is a face minus the shadows on it. Each shadow is convex, and
the difference of convex polygons is a union of disjoint convex pieces:

    A \\ B = ∪_i A ∩ H_1 ∩ ... ∩ H_{i-1} ∩ ¬H_i,

with H_i the inner half-planes of B's edges: each piece is A clipped by i
half-planes (Sutherland & Hodgman, "Reentrant polygon clipping", CACM 1974).
"""

from __future__ import annotations

import numpy as np

# Pieces with less area than this fraction of the clipped polygon's are slivers of rounding.
_SLIVER = 1e-14


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area, positive for counter-clockwise vertices."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def counter_clockwise(polygon: np.ndarray) -> np.ndarray:
    """The same polygon with counter-clockwise vertex order."""
    return polygon if signed_area(polygon) >= 0 else polygon[::-1].copy()


def clip_halfplane(polygon: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The part of a convex polygon where ``normal . y <= offset`` (Sutherland-Hodgman).

    Works in any dimension (vertices (M, D), `normal` (D,)); returns an
    (M', D) array, with M' = 0 when nothing is left.
    """
    f = polygon @ normal - offset
    out = []
    for i in range(len(polygon)):
        j = (i + 1) % len(polygon)
        if f[i] <= 0:
            out.append(polygon[i])
        if (f[i] < 0 < f[j]) or (f[j] < 0 < f[i]):
            out.append(polygon[i] + (polygon[j] - polygon[i]) * (f[i] / (f[i] - f[j])))
    return np.array(out).reshape(-1, polygon.shape[1])


def _nonempty(piece: np.ndarray, scale: float) -> bool:
    return len(piece) >= 3 and signed_area(piece) > _SLIVER * scale


def without_repeats(polygon: np.ndarray) -> np.ndarray:
    """Drop vertices equal to their predecessor (zero-length edges)."""
    keep = np.any(polygon != np.roll(polygon, 1, axis=0), axis=1)
    return polygon[keep]


def convex_difference(a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Disjoint convex pieces covering ``a \\ b``; both counter-clockwise and convex."""
    scale = abs(signed_area(a))
    pieces, rest = [], a
    for i in range(len(b)):
        edge = b[(i + 1) % len(b)] - b[i]
        outward = np.array([edge[1], -edge[0]])
        offset = float(outward @ b[i])
        outside = clip_halfplane(rest, -outward, -offset)
        if _nonempty(outside, scale):
            pieces.append(without_repeats(outside))
        rest = clip_halfplane(rest, outward, offset)
        if not _nonempty(rest, scale):
            break
    return pieces


def subtract_all(pieces: list[np.ndarray], shadows: list[np.ndarray]) -> list[np.ndarray]:
    """Disjoint convex pieces covering ``∪ pieces \\ ∪ shadows``."""
    for shadow in shadows:
        pieces = [p for piece in pieces for p in convex_difference(piece, shadow)]
    return pieces
