"""What a mesh object must be before any job runs: closed, oriented outward, no degenerate faces.

The probes' crossing logic needs an inside (SPEC §5): every edge is shared by exactly two faces
(closed, manifold), each traverses it the other way round (consistently oriented), and every
connected part encloses a positive signed volume (outward). A face with a repeated vertex or an
area below `DEGENERATE_AREA` times the squared extent has no normal. Each check that fails names
the defect, how many faces it touches and the first of them (`FIRST_FACES`), in one line.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

DEGENERATE_AREA = 1e-14  # relative to the mesh's squared bounding-box extent
FIRST_FACES = 5


def mesh_defect(vertices: np.ndarray, faces: np.ndarray) -> str | None:
    """The first defect of the mesh as one line, or None when it is a closed, outward, non-degenerate
    surface."""
    if len(faces) == 0:
        return "has no faces"
    for check in (_degenerate, _open, _inconsistent, _inside_out):
        problem = check(vertices, faces)
        if problem is not None:
            return problem
    return None


def _faces(what: str, bad: np.ndarray) -> str:
    bad = np.unique(bad)
    first = ", ".join(str(int(i)) for i in bad[:FIRST_FACES])
    return f"{what}: {len(bad)} faces, first {first}"


def _degenerate(vertices, faces):
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(v1 - v0, v2 - v0), axis=1)
    extent = float(np.max(vertices.max(axis=0) - vertices.min(axis=0)))
    bad = np.nonzero(repeated | ~(area > DEGENERATE_AREA * extent**2))[0]
    return _faces("degenerate faces (zero area)", bad) if bad.size else None


def _edges(faces, directed: bool):
    """One int64 key per edge of every face (3F,), in face order (undirected: the smaller vertex
    first), and the face of each."""
    a, b = faces.reshape(-1), faces[:, [1, 2, 0]].reshape(-1)
    if not directed:
        a, b = np.minimum(a, b), np.maximum(a, b)
    return a * (int(faces.max()) + 1) + b, np.repeat(np.arange(len(faces)), 3)


def _count(keys):
    """How many times each entry's key occurs."""
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    return counts[inverse]


def _open(vertices, faces):
    keys, face = _edges(faces, directed=False)
    per_edge = _count(keys)
    if np.any(per_edge == 1):
        return _faces("not closed (edges with one face only: a hole or a border)", face[per_edge == 1])
    if np.any(per_edge > 2):
        return _faces("not manifold (edges shared by more than two faces)", face[per_edge > 2])
    return None


def _inconsistent(vertices, faces):
    keys, face = _edges(faces, directed=True)
    twice = _count(keys) > 1  # a directed edge used by both of its faces: one is flipped
    return _faces("not consistently oriented (neighbouring faces wound the same way round an edge)",
                  face[twice]) if np.any(twice) else None


def _inside_out(vertices, faces):
    keys, face = _edges(faces, directed=False)
    order = np.argsort(keys, kind="stable")  # closed and manifold: every key twice, its two faces side by side
    pairs = face[order].reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(faces),) * 2)
    _, labels = connected_components(graph, directed=False)
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    centre = vertices.mean(axis=0)
    six_volume = np.einsum("ij,ij->i", v0 - centre, np.cross(v1 - centre, v2 - centre))
    volume = np.bincount(labels, weights=six_volume) / 6.0
    bad = np.nonzero(volume[labels] <= 0)[0]
    return _faces("inside out (a closed part encloses a negative volume: its faces point inwards)",
                  bad) if bad.size else None
