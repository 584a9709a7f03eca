"""The half-space as a finite box of medium, sized from the medium and the view.

The half-space z <= c becomes the box

    [x0 - M, x1 + M] x [y0 - M, y1 + M] x [c - M, c]

where [x0, x1] x [y0, y1] is the camera's footprint on the plane z = c (the
four corner rays of the view, intersected with the plane) and the margin

    M = MARGIN_LENGTHS * l,   l = max over channels of max(1/sigma_t, 1/sigma_tr)

with the diffusion length 1/sigma_tr (`Medium.diffusion_length`). The
diffusion profile falls off as exp(-r/l)/r^2 far from its centre, so light
that enters farther than M from the footprint, or reaches deeper than M, is a
share of about exp(-M/l) / (M/l) = exp(-6)/6 = 4e-4 of a pixel's value, below
the ground truth's noise (tests/test_mitsuba_scene.py doubles M and checks that
the image does not change beyond its noise). Paths run until they leave the
box (`scene_dict.rr_depth`), so a larger box costs time. Without absorption
1/sigma_tr is infinite: l is capped at MAX_LENGTH_MFP mean free paths and the
box then loses a fraction of the light of order 1 / MAX_LENGTH_MFP (a warning
says so).
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.camera import camera_frame
from bssrdf_api.errors import InputError

MARGIN_LENGTHS = 6.0
MAX_LENGTH_MFP = 100.0


def transport_length(medium) -> tuple[float, list[str]]:
    """l = max over channels of max(mean free path, diffusion length), capped; and warnings."""
    mfp = medium.mean_free_path
    cap = MAX_LENGTH_MFP * mfp
    diffusion = medium.diffusion_length
    warnings = []
    if np.any(diffusion > cap):
        warnings.append(f"half-space box: diffusion length {diffusion.tolist()} mm capped at {MAX_LENGTH_MFP:g} "
                        f"mean free paths; the box loses up to ~{1 / MAX_LENGTH_MFP:.0%} of the light")
    return float(np.max(np.maximum(mfp, np.minimum(diffusion, cap)))), warnings


def view_footprint(scene, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounding rectangle (lo (2,), hi (2,)) of the camera's view on the plane at height z."""
    cam = scene.camera
    view, right, up = camera_frame(cam)
    if view[2] > -1e-3:
        raise InputError(f"scene {scene.source}: camera", "must look down onto the half-space (view z < 0)")
    corners = np.array([cam.origin + sx * 0.5 * cam.width * right + sy * 0.5 * cam.height * up
                        for sx in (-1, 1) for sy in (-1, 1)])
    hits = corners + ((z - corners[:, 2]) / view[2])[:, None] * view
    return hits[:, :2].min(axis=0), hits[:, :2].max(axis=0)


def halfspace_box(scene, medium, margin_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The box (lo (3,), hi (3,)) that stands for the half-space, and any warnings.

    Parameters
    ----------
    scene : bssrdf_api.scene.Scene
        A scene whose object is a `HalfSpace`.
    medium : impl_mitsuba.medium.Medium
    margin_scale : float
        Multiplies the margin M and the depth (the convergence test uses 2).
    """
    z = float(scene.object.center[2])
    length, warnings = transport_length(medium)
    margin = margin_scale * MARGIN_LENGTHS * length
    lo, hi = view_footprint(scene, z)
    return (np.array([lo[0] - margin, lo[1] - margin, z - margin]),
            np.array([hi[0] + margin, hi[1] + margin, z]), warnings)
