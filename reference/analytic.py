"""The reference is the executable specification of the analytic shapes: a mesh object is out of it."""

from __future__ import annotations

from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject

NOT_APPLICABLE = "not applicable: analytic shapes only (the scene's object is a mesh; use --impl embree)"


def require_analytic(obj) -> None:
    """Raise the reference's one-line refusal for a mesh object."""
    if isinstance(obj, MeshObject):
        raise InputError("reference", NOT_APPLICABLE)
