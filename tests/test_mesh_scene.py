"""Mesh objects in the scene schema (bssrdf_api/scene.py, mesh.py, mesh_check.py): read with trimesh
from OBJ, PLY, STL and glTF, placed by units and a transform, refused in one line (exit 2) when open,
inconsistently or inwards oriented, or degenerate; the digest follows the content, not the path."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import trimesh

from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene, parse_scene
from tests.cli import bench
from tests.scenes import mesh_toml


def _write(tmp_path, mesh, name="m.obj", extra="", scene="s.toml"):
    mesh.export(tmp_path / name)
    (tmp_path / scene).write_text(mesh_toml(name, extra=extra))
    return tmp_path / scene


def _ball():
    return trimesh.creation.icosphere(subdivisions=2)


@pytest.mark.parametrize("suffix", ["obj", "ply", "stl", "glb"])
def test_every_format_gives_the_same_mesh_and_digest(tmp_path, suffix):
    ref = load_scene(_write(tmp_path, _ball(), "ref.ply", scene="ref.toml"))
    scene = load_scene(_write(tmp_path, _ball(), f"m.{suffix}"))
    assert len(scene.object.faces) == len(ref.object.faces) == 320
    assert np.isclose(scene.object.size, 2.0)
    assert np.allclose(np.sort(scene.object.vertices, axis=0), np.sort(ref.object.vertices, axis=0), atol=1e-6)


def test_the_digest_covers_the_content_not_the_path(tmp_path):
    a = load_scene(_write(tmp_path, _ball(), "a.ply"))
    (tmp_path / "sub").mkdir()
    shutil.copy(tmp_path / "a.ply", tmp_path / "sub" / "b.ply")
    (tmp_path / "sub" / "s.toml").write_text(mesh_toml("b.ply"))
    b = load_scene(tmp_path / "sub" / "s.toml")
    assert a.digest == b.digest
    moved = load_scene(_write(tmp_path, _ball(), "a.ply", extra="translation = [0.0, 0.0, 1e-3]", scene="t.toml"))
    assert moved.digest != a.digest
    assert a.translated([0.0, 0.0, 1e-3]).object.digest == moved.object.digest


def test_units_and_transform_place_the_mesh(tmp_path):
    scene = load_scene(_write(tmp_path, _ball(), "a.ply",
                              extra='units = "cm"\nscale = [1.0, 2.0, 1.0]\nrotation = [0.0, 0.0, 90.0]\n'
                                    'translation = [1.0, 0.0, 0.0]'))
    lo, hi = scene.object.vertices.min(axis=0), scene.object.vertices.max(axis=0)
    assert np.allclose(lo, [-19.0, -10.0, -10.0], atol=1e-9) and np.allclose(hi, [21.0, 10.0, 10.0], atol=1e-9)


def _refused(tmp_path, mesh, match, name="m.ply"):
    path = _write(tmp_path, mesh, name)
    with pytest.raises(InputError, match=match) as info:
        load_scene(path)
    assert "\n" not in str(info.value) and "object.path" in str(info.value)
    return str(info.value)


def test_an_open_mesh_is_refused_naming_the_first_faces(tmp_path):
    ball = _ball()
    open_ball = trimesh.Trimesh(ball.vertices, ball.faces[3:], process=False)
    message = _refused(tmp_path, open_ball, "not closed")
    assert "first " in message


def test_an_inside_out_mesh_is_refused(tmp_path):
    ball = _ball()
    _refused(tmp_path, trimesh.Trimesh(ball.vertices, ball.faces[:, ::-1], process=False), "inside out")


def test_an_inconsistently_oriented_mesh_is_refused_naming_the_flipped_face(tmp_path):
    ball = _ball()
    faces = ball.faces.copy()
    faces[7] = faces[7, ::-1]
    message = _refused(tmp_path, trimesh.Trimesh(ball.vertices, faces, process=False), "not consistently oriented")
    assert "first" in message and " 7" in message


def test_a_degenerate_face_is_refused(tmp_path):
    ball = _ball()
    v = np.concatenate([ball.vertices, ball.vertices[ball.faces[0]].mean(axis=0, keepdims=True)])
    a, b, c = ball.faces[0]
    faces = np.concatenate([ball.faces[1:], [[a, b, len(v) - 1], [b, c, len(v) - 1], [c, a, len(v) - 1]]])
    # a fourth point pushed into the plane of a face: closed and oriented, one face of zero area
    v[-1] = v[a]
    _refused(tmp_path, trimesh.Trimesh(v, faces, process=False), "degenerate")


def test_the_cli_refuses_an_open_mesh_in_one_line_with_exit_2(tmp_path):
    ball = _ball()
    path = _write(tmp_path, trimesh.Trimesh(ball.vertices, ball.faces[1:], process=False), "m.ply")
    done = bench("render", "--scene", path, "--spp", "2", "--out", tmp_path / "x.exr")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and "not closed" in done.stderr
    assert not (tmp_path / "x.exr").exists()


@pytest.mark.parametrize("field, value, match", [("units", '"furlong"', "object.units"),
                                                 ("scale", "-1.0", "object.scale"),
                                                 ("triangles", "100", "object.triangles")])
def test_bad_mesh_fields_name_the_field(tmp_path, field, value, match):
    with pytest.raises(InputError, match=match):
        load_scene(_write(tmp_path, _ball(), "a.ply", extra=f"{field} = {value}"))


def test_a_mesh_file_or_a_generator_not_both():
    data = {"name": "x", "object": {"shape": "mesh", "generator": "fin", "path": "a.obj"},
            "lights": [{"type": "directional", "direction": [0, 0, 1], "irradiance": [1, 1, 1]}],
            "camera": {"type": "orthographic", "origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                       "width": 2.0, "resolution": [8, 8]}}
    with pytest.raises(InputError, match="exactly one of path"):
        parse_scene(data)


@pytest.mark.parametrize("name", ["fin", "crease", "pleat", "bumpy"])
def test_built_in_meshes_are_closed_outward_and_deterministic(name):
    from bssrdf_api.mesh import mesh_from_generator
    a = load_scene(name)
    mesh_from_generator.cache_clear()  # made again, not remembered
    b = load_scene(name)
    assert a.object is not b.object and a.digest == b.digest
    assert np.array_equal(a.object.vertices, b.object.vertices) and np.array_equal(a.object.faces, b.object.faces)


def test_the_fin_thickness_spans_a_tenth_to_two_rm_along_it():
    from bssrdf_api.meshes.fin import RM
    from tests.brute_force import segment_crossings
    obj = load_scene("fin").object
    widths = []
    for x in np.linspace(-1.8, 1.8, 19):
        z0 = 0.6 * (x / 2.0) ** 2  # the bend at the centre line
        t, _ = segment_crossings(obj.vertices, obj.faces, np.array([x, 0.0, z0 + 2.0]), np.array([0, 0, -1.0]), 4.0)
        assert len(t) == 2
        widths.append(t[1] - t[0])
    assert min(widths) < 0.1 * RM and max(widths) > 1.95 * RM and np.all(np.diff(widths) > 0)


def test_a_scenes_mesh_file_travels_with_its_job(tmp_path):
    """A worker reads the scene from a copy (suites/worker.py `local_inputs`): the mesh file it names
    by a relative path, ../ included, comes along, and the copy is the same scene."""
    from suites.jobs import Job
    from suites.worker import input_files, local_inputs
    (tmp_path / "meshes").mkdir()
    (tmp_path / "scenes").mkdir()
    _ball().export(tmp_path / "meshes" / "ball.ply")
    (tmp_path / "scenes" / "s.toml").write_text(mesh_toml("../meshes/ball.ply"))
    job = Job(impl="embree", scene="s.toml", spp=2, seed=0, profile="gaussian:v=0.01",
              strategy="mis-uniform/mis/all", scene_src=str(tmp_path / "scenes" / "s.toml"))
    inputs = input_files(job)
    assert inputs["scene_mesh"][0] == "../meshes/ball.ply"
    with local_inputs(job, inputs) as local:
        assert not local.scene_src.startswith(str(tmp_path))
        assert load_scene(local.scene_src).digest == load_scene(job.scene_src).digest
