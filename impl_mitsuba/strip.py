"""A ground truth that does not change along the image's rows, rendered as one row and repeated.

The plane (a half-space under directional lights, shadowed by an occluder
whose edge runs along the image's vertical axis) gives the same radiance in
every row of a column. Its ground truth is therefore one row of pixel-centre
rays (the middle row of the camera's rays, in the same Mitsuba scene) rendered
at the requested samples per pixel, and repeated over the rows: each pixel
has the precision of that many samples at 1/H of the cost.

Pixels of one column then share their samples. So that a comparison which
treats pixels as independent keeps its false-positive rate, the repeated
image carries the **effective variance** ``H * s^2 / n`` per pixel (H the
rows sharing a sample): the variance of the image mean computed as
``sum(var) / (H W)^2`` is then exactly the true one, ``sum_columns(s^2/n) /
W^2``, and per-pixel tests become conservative (never anti-conservative:
Šidák's bound holds for correlated two-sided tests). Comparisons that know the
strip (`marginal`: ``model-error``, ``fit-profile``) use the row itself with its
true per-pixel variance ``s^2 / n``. ``extra["strip"]`` (and the EXR's
metadata) records the row and H.

`invariant_rows` decides when the image is invariant: the object is a
half-space, the image's vertical axis lies in its surface, and every
occluder's shadow (along each light) and outline (along the view) crosses the
half-space's box only with edges along that axis.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.camera import camera_frame
from bssrdf_api.scene import HalfSpace

TOLERANCE = 1e-9  # relative: an axis "lies in the surface", an edge "runs along the axis"


def _shadow_is_invariant(corners, along, axis, normal, level, box_lo, box_hi) -> bool:
    """The rectangle projected along `along` onto the plane n.x = level meets the box with edges along `axis`."""
    denom = float(along @ normal)
    if abs(denom) < TOLERANCE:
        return False
    hits = corners + ((level - corners @ normal) / denom)[:, None] * along
    box = np.array([[x, y] for x in (box_lo[0], box_hi[0]) for y in (box_lo[1], box_hi[1])])
    s_box = box @ axis[:2]
    s_lo, s_hi = s_box.min(), s_box.max()
    for a, b in zip(hits, np.roll(hits, -1, axis=0)):
        edge = b - a
        length = float(np.linalg.norm(edge))
        across = np.linalg.norm(edge - (edge @ axis) * axis)
        outside = min(a @ axis, b @ axis) >= s_hi or max(a @ axis, b @ axis) <= s_lo
        if length > 0 and across > TOLERANCE * length and not outside:
            return False
    return True


def invariant_rows(scene, box_lo, box_hi) -> bool:
    """Whether `scene`'s ground truth is the same in every row (see the module docstring).

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
    box_lo, box_hi : (3,) arrays
        The half-space's box (`impl_mitsuba.halfspace.halfspace_box`): where the medium is.
    """
    if not isinstance(scene.object, HalfSpace):
        return False
    view, _, up = camera_frame(scene.camera)
    if abs(up[2]) > TOLERANCE:
        return False
    normal, level = np.array([0.0, 0.0, 1.0]), float(scene.object.center[2])
    directions = [light.direction for light in scene.lights] + [view]
    return all(_shadow_is_invariant(rect.corners, d, up, normal, level, box_lo, box_hi)
               for rect in scene.occluders for d in directions)


def strip_row(height: int) -> int:
    """The row of the camera's rays that is rendered: the middle one."""
    return height // 2


def broadcast(mean_row, var_row, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The row repeated over `height` rows: mean (H, W, 3) and the effective variance H * var (H, W, 3)."""
    mean = np.broadcast_to(mean_row, (height, *mean_row.shape)).copy()
    var = np.broadcast_to(height * var_row, (height, *var_row.shape)).copy()
    return mean, var


def strip_fields(height: int) -> dict:
    """What the EXR records about a repeated row."""
    return {"row": strip_row(height), "rows_sharing_samples": height,
            "variance": "effective: rows_sharing_samples x the row's variance of the mean"}


def marginal(result) -> tuple[np.ndarray, np.ndarray, int]:
    """The rendered rows and their true per-pixel variance of the mean, and how many rows share each sample.

    For a result without a strip every row is its own: (mean, var, 1).
    """
    strip = result.extra.get("strip")
    if not strip:
        return result.mean, result.var, 1
    shared = int(strip["rows_sharing_samples"])
    row = int(strip["row"])
    return result.mean[row:row + 1], result.var[row:row + 1] / shared, shared
