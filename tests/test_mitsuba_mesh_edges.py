"""No path lost on a mesh object's shared edges (impl_mitsuba/edge_safe_mesh.py): a box 7.77 mm wide
read as a mesh file (two triangles per face), lit and seen straight down, with pixel centres exactly
on both diagonals of its top face. Without the grown copies (the mutation `plain_mesh`) camera rays
through a diagonal slip between the two triangles (issue 12; 6 of the 29 diagonal pixels at this
size, none at 5.98 or 3.14 mm: it depends on the float32 coordinates) and their pixels fall below a
fifth of the mean; with them no pixel does, and the diagonal pixels' mean matches the others'
(|z| under 3.3, a two-sided 1e-3 test)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from bssrdf_api.scene import load_scene
from impl_mitsuba import edge_safe_mesh
from impl_mitsuba.ground_truth import render_passes
from impl_mitsuba.medium import parse_medium
from impl_mitsuba.variant import choose_variant
from tests.scenes import mesh_toml

Z_BOUND = 3.3  # two-sided normal quantile at 1e-3


@pytest.fixture
def plain_mesh(monkeypatch):
    """The mesh's own triangles alone: the defect the grown copies fix."""
    monkeypatch.setattr(edge_safe_mesh, "MAX_GROWTH", 0.0)


def _diagonal(tmp_path) -> tuple[float, int]:
    """|z| of the diagonal pixels' mean against the others', and how many of them were lost."""
    box = trimesh.creation.box(extents=[7.77, 7.77, 3.0])
    box.apply_translation([0.0, 0.0, -1.5])
    box.export(tmp_path / "box.ply")
    (tmp_path / "s.toml").write_text(mesh_toml("box.ply", name="mesh-box", height=1.0, width=1.2, resolution=15))
    scene = load_scene(tmp_path / "s.toml")
    variant, _ = choose_variant()
    if variant.startswith("scalar"):
        pytest.skip(f"{variant}: too slow for this test")
    result = render_passes(scene, parse_medium("sigma_t=20,albedo=0.9"), 32, 1, variant, strip="off")
    i, j = np.indices(result.mask.shape)
    diagonal = (i == j) | (i + j == 14)
    value, var = result.mean[..., 0], result.var[..., 0]
    d, o = value[diagonal], value[~diagonal]
    z = abs(d.mean() - o.mean()) / np.sqrt(var[diagonal].mean() / d.size + var[~diagonal].mean() / o.size)
    return z, int(np.sum(d < 0.2 * o.mean()))


def test_no_path_is_lost_on_a_mesh_objects_shared_edges(tmp_path):
    z, lost = _diagonal(tmp_path)
    assert lost == 0 and z < Z_BOUND


def test_the_plain_mesh_loses_paths_on_the_diagonals(tmp_path, plain_mesh):
    assert _diagonal(tmp_path)[1] > 0
