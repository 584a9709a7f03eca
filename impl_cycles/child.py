"""The Cycles side of `impl_cycles`: one process that builds a scene in Blender and renders it per seed.

Run as ``python -S child.py JOB.json OUT_DIR`` with the bpy directory first on ``sys.path``
(`impl_cycles.process`): bpy 5.0.1 pins numpy < 2, so it lives apart from the harness's own
packages, and this file imports nothing of ours. The job (`impl_cycles.job.scene_job`) holds plain
lists: the object's triangles, the occluders' triangles, the material, the sun lamps, the camera,
the seeds and their sample counts. Each render's RGB goes to ``OUT_DIR/render-<k>.npy`` (H, W, 3),
row 0 at the top, as Cycles computed it (no view transform).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def _mesh_object(bpy, name, vertices, faces):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in vertices], [], [tuple(f) for f in faces])
    mesh.validate()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _sphere_object(bpy, name, sphere):
    """Blender's icosphere: an icosahedron subdivided `subdivisions` times, vertices on the sphere."""
    import bmesh

    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=sphere["subdivisions"], radius=sphere["radius"])
    bm.to_mesh(mesh)
    bm.free()
    mesh.shade_smooth()  # the exit point's diffuse BSDF takes the interpolated normal (the disk, Ng)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = sphere["center"]
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _material(bpy, spec):
    """The object's material: the Subsurface Scattering node (method BURLEY or RANDOM_WALK) or a Diffuse BSDF."""
    mat = bpy.data.materials.new(spec["kind"])
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    if spec["kind"] == "burley":
        node = nodes.new("ShaderNodeSubsurfaceScattering")
        node.falloff = "BURLEY"
        node.inputs["Color"].default_value = (*spec["color"], 1.0)
        node.inputs["Radius"].default_value = tuple(spec["radius"])
        node.inputs["Scale"].default_value = spec["scale"]
        links.new(node.outputs["BSSRDF"], out.inputs["Surface"])
    elif spec["kind"] == "random_walk":  # the node's own walk (docs/cycles.md, bssrdf_api.cycles_random_walk)
        node = nodes.new("ShaderNodeSubsurfaceScattering")
        node.falloff = "RANDOM_WALK"
        node.inputs["Color"].default_value = (*spec["color"], 1.0)
        node.inputs["Radius"].default_value = tuple(spec["radius"])
        for name in ("Scale", "IOR", "Roughness", "Anisotropy"):
            node.inputs[name].default_value = spec[name.lower()]
        links.new(node.outputs["BSSRDF"], out.inputs["Surface"])
    elif spec["kind"] == "diffuse":
        node = nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = (*spec["color"], 1.0)
        node.inputs["Roughness"].default_value = 0.0
        links.new(node.outputs["BSDF"], out.inputs["Surface"])
    else:
        raise ValueError(f"unknown material {spec['kind']!r}")
    return mat


def _look(obj, forward, up, mathutils):
    """Orient `obj` so that its local -Z is `forward` and its local +Y is along `up`."""
    f = mathutils.Vector(forward).normalized()
    right = f.cross(mathutils.Vector(up)).normalized()
    true_up = right.cross(f)
    rot = mathutils.Matrix((right, true_up, -f)).transposed()
    obj.rotation_euler = rot.to_euler()


def build(bpy, job):
    import mathutils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = None  # a new world lights everything with a grey background
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = 1
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.use_preview_denoising = False
    c.light_sampling_threshold = 0.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.max_bounces = job["max_bounces"]
    c.diffuse_bounces = job["max_bounces"]
    c.glossy_bounces = c.transmission_bounces = c.volume_bounces = c.transparent_max_bounces = 0
    c.caustics_reflective = c.caustics_refractive = False
    c.use_light_tree = False
    c.min_light_bounces = c.min_transparent_bounces = 0
    c.sampling_pattern = job["sampling_pattern"]
    c.pixel_filter_type = "BLACKMAN_HARRIS"  # a box filter spreads the rays over the pixel at any width
    c.filter_width = 0.01  # camera rays within 0.008 px of the pixel centre (docs/measured/cycles-filter.md)
    c.seed, c.use_animated_seed = 0, False
    scene.render.threads_mode = "FIXED"
    scene.render.threads = job["threads"]
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
    scene.render.use_compositing = False
    scene.render.use_sequencer = False
    scene.render.film_transparent = True  # alpha: the object's coverage (0 or 1 with pixel-centre rays)

    geometry = job["object"]
    obj = (_sphere_object(bpy, "object", geometry["sphere"]) if "sphere" in geometry
           else _mesh_object(bpy, "object", geometry["vertices"], geometry["faces"]))
    obj.data.materials.append(_material(bpy, job["material"]))
    for k, occ in enumerate(job["occluders"]):
        o = _mesh_object(bpy, f"occluder{k}", occ["vertices"], occ["faces"])
        black = bpy.data.materials.new("black")
        black.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0, 0, 0, 1)
        black.node_tree.nodes["Principled BSDF"].inputs["Specular IOR Level"].default_value = 0.0
        o.data.materials.append(black)
        o.visible_camera = False  # a shadow caster only
        o.visible_diffuse = o.visible_glossy = o.visible_transmission = o.visible_volume_scatter = False
    for k, light in enumerate(job["lights"]):
        strength = max(light["irradiance"])
        data = bpy.data.lights.new(f"sun{k}", "SUN")
        data.energy = strength  # W/m^2: the irradiance of a surface facing the sun
        data.color = tuple(e / strength for e in light["irradiance"]) if strength > 0 else (0, 0, 0)
        data.angle = 0.0  # a delta light
        data.use_shadow = True
        sun = bpy.data.objects.new(f"sun{k}", data)
        scene.collection.objects.link(sun)
        d = light["direction"]
        _look(sun, [-x for x in d], [0, 0, 1] if abs(d[2]) < 0.9 else [0, 1, 0], mathutils)

    cam = job["camera"]
    data = bpy.data.cameras.new("camera")
    data.type = "ORTHO"
    data.sensor_fit = "HORIZONTAL"
    data.ortho_scale = cam["width"]
    data.clip_start, data.clip_end = 1e-6, 1e6
    camera = bpy.data.objects.new("camera", data)
    scene.collection.objects.link(camera)
    camera.location = cam["origin"]
    frame = mathutils.Matrix((cam["right"], cam["up"], [-v for v in cam["view"]])).transposed()
    camera.rotation_euler = frame.to_euler()  # local +X right, +Y up, -Z the view (bssrdf_api.camera)
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = cam["resolution"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "NONE"
    return scene


def render_all(bpy, scene, job, out_dir: Path):
    import numpy as np

    w, h = job["camera"]["resolution"]
    seconds = {"wall": [], "cpu": []}  # per render: wall time, and this process's CPU time (all its threads)
    for k, (seed, spp) in enumerate(zip(job["seeds"], job["samples"])):
        scene.cycles.seed = seed
        scene.cycles.samples = spp
        path = out_dir / f"render-{k}.exr"
        scene.render.filepath = str(path)
        start, cpu = time.perf_counter(), time.process_time()
        bpy.ops.render.render(write_still=True)
        seconds["wall"].append(time.perf_counter() - start)
        seconds["cpu"].append(time.process_time() - cpu)
        image = bpy.data.images.load(str(path))
        image.colorspace_settings.name = "Non-Color"
        pixels = np.array(image.pixels[:], dtype=np.float32).reshape(h, w, 4)[::-1]  # RGBA
        bpy.data.images.remove(image)
        path.unlink()
        np.save(out_dir / f"render-{k}.npy", np.ascontiguousarray(pixels))
    (out_dir / "seconds.json").write_text(json.dumps(seconds))


def main(argv) -> int:
    if argv[1:] == ["--probe"]:
        import bpy  # noqa: F401 - can it load (its X and GL libraries)?
        return 0
    job = json.loads(Path(argv[1]).read_text())
    out_dir = Path(argv[2])
    import bpy

    scene = build(bpy, job)
    if job.get("blend"):
        scene.cycles.samples = job["export_samples"]
        scene.render.filepath = "//render.exr"
        bpy.ops.wm.save_as_mainfile(filepath=job["blend"])
    render_all(bpy, scene, job, out_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
