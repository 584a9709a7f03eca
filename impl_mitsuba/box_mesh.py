"""A box (and a quad) as a triangle mesh that no ray slips through: overlapping triangulations, faces past the edges.

Mitsuba 3 has no analytic box (its ``cube`` and, since 3.5, its
``rectangle`` are two-triangle-per-face meshes), and its triangle test
(Embree, not in robust mode) is not watertight: a ray exactly through the
edge two triangles share can miss both. Orthographic camera rays fall on such
edges wherever a face's diagonal or the box's edge projects through a pixel
centre (measured: in a half-space box every pixel centre on the top face's
diagonal lost its path, and 25% of the rays through a cube's edge seen along
its diagonal entered without a transition and left through the back face),
and the shadow rays of a light along the camera follow the camera ray through
the same edge. So each face is laid down three times, coplanar, with interior
edges that have no point in common:

- split along the diagonal A'C', split along B'D' (the two meet only at the
  face centre), and a fan from E' = A' + (B' - A')/3 (its edges E'C', E'D'
  miss the centre);

and each face is extended by ``FIN`` times the box's size past its edges, so
a ray exactly through an edge of the box lies inside the extended faces of
both faces that meet there. Every ray that meets the box therefore hits at
least one copy of the face it meets. A second hit of a coplanar copy is
harmless: volpath sets the medium to ``target_medium(d)`` at each null
crossing (interior when ``d . n < 0``), so entering or leaving twice is
entering or leaving once. The extensions are slivers ``FIN`` wide outside
the box; a ray that meets one and not the box is mis-tracked, a share of the
rays of order ``FIN`` (1e-6) near the box's silhouette, far below any
ground truth's noise. Occluders (opaque quads) get the three triangulations
too: a shadow ray through a two-triangle occluder's diagonal would leak light.
"""

from __future__ import annotations

import numpy as np

FIN = 1e-6  # extension of each face past the box's edges, relative to the box's largest extent

# (normal, u, v) with u x v = normal: the outward normal of each face and its in-plane axes
_FACES = [((0, +1), (1, +1), (2, +1)), ((0, -1), (2, +1), (1, +1)),
          ((1, +1), (2, +1), (0, +1)), ((1, -1), (0, +1), (2, +1)),
          ((2, +1), (0, +1), (1, +1)), ((2, -1), (1, +1), (0, +1))]

# triangles over the face's corners A', B', C', D' (0-3) and E' (4), counter-clockwise seen from outside
_TRIANGULATIONS = [(0, 1, 2), (0, 2, 3),            # diagonal A'C'
                   (0, 1, 3), (1, 2, 3),            # diagonal B'D'
                   (4, 1, 2), (4, 2, 3), (4, 3, 0)]  # fan from E'


def _unit(axis: int, sign: int) -> np.ndarray:
    e = np.zeros(3)
    e[axis] = sign
    return e


def quad_arrays(corners) -> tuple[np.ndarray, np.ndarray]:
    """The three triangulations of the planar quad A, B, C, D (in order): vertices (5, 3), triangles (7, 3)."""
    a, b, c, d = (np.asarray(p, dtype=np.float64) for p in corners)
    return np.array([a, b, c, d, a + (b - a) / 3.0]), np.array(_TRIANGULATIONS, dtype=np.uint32)


def box_mesh_arrays(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions (6 * 5, 3) and triangles (6 * 7, 3) of the box [lo, hi], outward-facing.

    Parameters
    ----------
    lo, hi : (3,) array_like
        Opposite corners of the axis-aligned box.
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    fin = FIN * float(np.max(hi - lo))
    vertices, triangles = [], []
    for (n_axis, n_sign), (u_axis, _), (v_axis, _) in _FACES:
        n, u, v = _unit(n_axis, n_sign), _unit(u_axis, 1), _unit(v_axis, 1)
        c = centre + half[n_axis] * n
        hu, hv = half[u_axis] + fin, half[v_axis] + fin
        face_vertices, face_triangles = quad_arrays([c - hu * u - hv * v, c + hu * u - hv * v,
                                                     c + hu * u + hv * v, c - hu * u + hv * v])
        triangles.append(face_triangles + 5 * len(vertices))
        vertices.append(face_vertices)
    return np.concatenate(vertices), np.concatenate(triangles)


def mesh(vertices, triangles, props: dict, name: str):
    """A Mitsuba mesh of these triangles, with `props` (loaded dictionaries: bsdf, interior); a variant must be set."""
    import mitsuba as mi
    properties = mi.Properties()
    for key, value in props.items():
        properties[key] = mi.load_dict(value)
    out = mi.Mesh(name, len(vertices), len(triangles), properties, has_vertex_normals=False,
                  has_vertex_texcoords=False)
    params = mi.traverse(out)
    # the buffers' own array types (JIT arrays, or dr.scalar arrays in scalar variants)
    params["vertex_positions"] = type(params["vertex_positions"])(np.asarray(vertices, np.float32).ravel())
    params["faces"] = type(params["faces"])(np.asarray(triangles, np.uint32).ravel())
    params.update()
    return out


def box_mesh(lo, hi, bsdf: dict, interior: dict, name: str = "box"):
    """The box's mesh (`box_mesh_arrays`) with its boundary BSDF and interior medium (Mitsuba dictionaries)."""
    return mesh(*box_mesh_arrays(lo, hi), {"bsdf": bsdf, "interior": interior}, name)


def quad_mesh(corners, bsdf: dict, name: str = "quad"):
    """An opaque quad (an occluder) laid down the same way, so no shadow ray slips through its diagonal."""
    return mesh(*quad_arrays(corners), {"bsdf": bsdf}, name)
