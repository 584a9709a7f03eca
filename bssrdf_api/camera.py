"""Orthographic primary rays (SPEC §5 camera), one per pixel centre.

Convention shared by every implementation: ``right = normalize(view x up)``,
``up' = right x view``; pixel column j grows along `right`, row i (row 0 at the
top of the image) grows along ``-up'``.
"""

from __future__ import annotations

import numpy as np

from bssrdf_api.scene import OrthographicCamera


def camera_frame(camera: OrthographicCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit view direction, right and up vectors."""
    view = camera.target - camera.origin
    view = view / np.linalg.norm(view)
    right = np.cross(view, camera.up)
    right /= np.linalg.norm(right)
    return view, right, np.cross(right, view)


def orthographic_rays(camera: OrthographicCamera) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins, shape (H, W, 3), and the shared direction, shape (3,)."""
    view, right, up = camera_frame(camera)
    w, h = camera.resolution
    x = ((np.arange(w) + 0.5) / w - 0.5) * camera.width
    y = (0.5 - (np.arange(h) + 0.5) / h) * camera.height
    origins = camera.origin + x[None, :, None] * right + y[:, None, None] * up
    return origins, view
