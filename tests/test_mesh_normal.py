"""A shading point on a mesh object (`estimate --at`): the normal of the face it lies on, or one line naming
`--at` when it is off the surface or on an edge where the faces' normals differ."""

from __future__ import annotations

import numpy as np
import pytest

from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene
from reference.surface import surface_normal


@pytest.fixture(scope="module")
def pleat():
    return load_scene("pleat").object


def test_a_face_centre_has_its_face_normal(pleat):
    for f in (0, len(pleat.faces) // 2, len(pleat.faces) - 1):
        centre = pleat.vertices[pleat.faces[f]].mean(axis=0)
        np.testing.assert_allclose(surface_normal(pleat, centre), pleat.normals[f], atol=1e-12)


def test_a_point_off_the_surface_is_refused(pleat):
    centre = pleat.vertices[pleat.faces[0]].mean(axis=0)
    with pytest.raises(InputError, match="not on the mesh's surface") as info:
        surface_normal(pleat, centre + 1e-3 * pleat.size * pleat.normals[0])
    assert info.value.field == "--at"


def test_a_point_on_a_fold_is_refused(pleat):
    """The pleat's folds are 90 degrees: a vertex shared by faces of different normals has no normal."""
    shared = [v for v in range(len(pleat.vertices))
              if np.ptp(pleat.normals[np.nonzero((pleat.faces == v).any(axis=1))[0]], axis=0).max() > 0.5]
    with pytest.raises(InputError, match="edge or vertex"):
        surface_normal(pleat, pleat.vertices[shared[0]])
