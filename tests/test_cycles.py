"""Blender Cycles as an implementation (impl_cycles): every scene-building choice shown by a real Cycles
render (16 x 16 px), and the `cycles-burley` mapping shown against Cycles' own images.

The bias checks use the harness's own test (metrics.bias, Hotelling's T^2 over the 16 independent
Cycles renders, each with its own seed): its false-positive rate is the level asked for (1% here),
measured for batch-mean tests on known-null cases in docs/statistics.md. Its power is shown by the
mutation `test_mapping_mutation_is_detected`: the mapping of Cycles 2.8 (Burley's albedo fit,
d 2.96 times smaller at Color 0.2) on a Cycles render at 4096 spp is detected with p < 1e-4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bssrdf_api.contract import check_result
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene
from impl_cycles import install
from impl_cycles import render as cycles
from metrics import bias
from reference.cycles_burley import truncated_mass
from reference.exact import exact_image
from reference.profile import parse_profile
from tools.cycles_checks import edited_scene

needs_cycles = pytest.mark.skipif(install.unavailable() is not None, reason=str(install.unavailable()))
GREY = "cycles-burley:color=0.8,radius=1,scale=1"
COLOURED = "cycles-burley:color=0.8:0.5:1.0,radius=1:0.2:0.1,scale=1"


def _p(result, ref, mask):
    err = bias.image_error(result.mean, result.var, ref, mask, result.spp, batches=result.batches,
                           cov=result.cov, m3=result.m3)
    return bias.p_value(err)


@needs_cycles
def test_a_fully_lit_plane_is_the_colour_in_every_pixel():
    """No occluder, light at normal incidence: Cycles' value is Color/pi, the image Color (pi x), in every
    pixel to float32 rounding: no world light, nothing clamped or denoised, the renormalised profile.
    Only the N-axis probes find the plane (weight 1 / pi_N = 2, the others 0): exact per render only
    because Cycles' Sobol points split 16 samples 8 / 8 between N and T, B (16 samples per render; with
    one sample per render each render reads 0 or 2 Color). A grey Radius: with coloured radii the
    weights K_c / mean_k K_k vary per sample."""
    r = cycles.render(edited_scene(occluders=False), parse_profile(COLOURED.replace("radius=1:0.2:0.1", "radius=0.5")),
                      None, 256, 0, threads=1)
    check_result("cycles", r, (16, 16))
    assert r.mask.all()
    np.testing.assert_allclose(r.mean, np.broadcast_to([0.8, 0.5, 1.0], r.mean.shape), rtol=3e-6)


@needs_cycles
def test_the_shadow_step_is_where_the_exact_image_has_it():
    """A Lambertian control under the plane's occluder moved to x = 0.03 mm (inside pixel column 8, whose
    centre is x = 0.0625): rays through pixel centres give 0 left of the step and A E right of it, in
    every pixel (a ray anywhere in the pixel would read 0.76 A E in column 8; Blender's box filter does)."""
    r = cycles.render_material(edited_scene(edge_x=0.03), {"kind": "diffuse", "color": [0.5, 0.25, 1.0]},
                               1.0, 16, 0, threads=1)
    x = (np.arange(16) + 0.5) / 16 * 2.0 - 1.0
    want = np.where(x > 0.03, 1.0, 0.0)[None, :, None] * np.array([0.5, 0.25, 1.0])
    np.testing.assert_allclose(r.mean, np.broadcast_to(want, r.mean.shape), rtol=3e-6, atol=1e-7)


@needs_cycles
def test_a_lambertian_control_follows_the_cosine_law():
    """A Diffuse BSDF (Color A) under a sun at 60 degrees from the normal reads A E cos(60) = A / 2."""
    light = (math.sin(math.pi / 3), 0.0, math.cos(math.pi / 3))
    r = cycles.render_material(edited_scene(light=light, occluders=False), {"kind": "diffuse", "color": [0.5, 0.5, 0.5]},
                               1.0, 16, 0, threads=1)
    np.testing.assert_allclose(r.mean, 0.25, rtol=3e-6)


@needs_cycles
@pytest.mark.parametrize("spec", [GREY, COLOURED])
def test_the_mapping_matches_cycles_on_the_plane(spec):
    """The exact image of `cycles-burley` (d = Radius Scale / 4 pi, weight Color / F(16 d)) is what Cycles
    renders across the plane's shadow step, moved to x = 0.5 so that the image mean depends on the
    profile's width (a step centred in the view gives C/2 for any symmetric profile): no bias detected
    at 1% (1024 spp, 16 renders)."""
    scene, profile = edited_scene(edge_x=0.5), parse_profile(spec)
    r = cycles.render(scene, profile, None, 1024, 3, threads=1)
    ref, mask = exact_image(scene, profile)
    assert _p(r, ref, mask) > 0.01


@needs_cycles
def test_mapping_mutation_is_detected():
    """Power: Cycles 2.8's mapping (d = l / s, s = 1.9 - A + 3.5 (A - 0.8)^2 = 2.96 at A = 0.2) against a
    render of Color 0.2 at 4096 spp is detected with p < 1e-4 (at Color 0.8, s = 1.1, the 0.5% it moves the image
    mean is near this size's detection limit: docs/measured/cycles-mapping.md)."""
    scene = edited_scene(edge_x=0.5)
    r = cycles.render(scene, parse_profile("cycles-burley:color=0.2,radius=1,scale=1"), None, 4096, 3, threads=1)
    ref, mask = exact_image(scene, parse_profile(f"burley:d={1.0 / (4.0 * math.pi) / 2.96}"))
    assert _p(r, 0.2 / truncated_mass() * ref, mask) < 1e-4


@needs_cycles
def test_the_slab_is_brighter_by_the_radial_density():
    """Through the 0.25 mm slab Cycles is 1.70 x the exact value (grey Radius 1): its disk estimator divides
    radial densities, K(r) / K(rho) with K(r) = 2 pi r R(r), an extra r / rho >= 1 (docs/cycles.md).
    The image-mean ratio is 1.70 within 4 standard errors, and the bias is detected."""
    scene, profile = edited_scene("slab"), parse_profile(GREY)
    r = cycles.render(scene, profile, None, 256, 5, threads=1)
    ref, mask = exact_image(scene, profile)
    means = r.batches[mask].mean(axis=0)[:, 0] / ref[mask][:, 0].mean()
    assert abs(means.mean() - 1.700) < 4 * means.std(ddof=1) / math.sqrt(len(means))
    assert _p(r, ref, mask) < 1e-6


def test_a_profile_cycles_cannot_express_is_refused_by_name():
    for spec in ("gaussian:v=0.01", "skin", "cubic:R=0.3", "burley:d=0.05"):
        with pytest.raises(InputError, match=spec.split(":")[0]):
            cycles.render(edited_scene(), parse_profile(spec), None, 16, 0)


def test_without_bpy_cycles_is_refused_with_the_install_command(monkeypatch, tmp_path):
    monkeypatch.setenv("BSSRDF_BENCH_BPY", str(tmp_path))
    install.unavailable.cache_clear()
    try:
        with pytest.raises(InputError, match="pip install --target"):
            cycles.render(edited_scene(), parse_profile(GREY), None, 16, 0)
    finally:
        monkeypatch.undo()
        install.unavailable.cache_clear()


def test_the_cycles_burley_spec_is_checked():
    for bad in ("cycles-burley:color=0.8,radius=1,ior=1.4", "cycles-burley:color=0.8,radius=1:0,scale=1",
                "cycles-burley:color=0,radius=1,scale=1", "cycles-burley:color=a,radius=1,scale=1"):
        with pytest.raises(InputError):
            parse_profile(bad)
    left_out = parse_profile("cycles-burley:color=0.8,radius=1")   # the node's default Scale, 0.05
    assert left_out.spec == parse_profile("cycles-burley:color=0.8,radius=1,scale=0.05").spec
    p = parse_profile(COLOURED)
    assert len(p.lobes) == 3 and np.allclose(p.rm, 16 * np.array([1, 0.2, 0.1]) / (4 * math.pi))
    assert np.allclose(p.weights.sum(axis=0), np.array([0.8, 0.5, 1.0]) / 0.9963790093708328)


@needs_cycles
def test_cycles_and_our_model_of_it_agree_on_the_slab():
    """Real Cycles and the fast path's `cycles-5.0` (its algorithm read from the source), compared with each
    other, not with the exact value: image means within 4 standard errors of their difference (coloured
    radii, the slab's largest deviations from the exact value: 1.38 R, 6.3 G)."""
    from impl_numpy.render import render as fast_render
    from reference.strategy import Strategy

    scene, profile = edited_scene("slab"), parse_profile("cycles-burley:color=0.8,radius=1:0.2:0.1,scale=1")
    a = cycles.render(scene, profile, None, 512, 7, threads=1)
    b = fast_render(scene, profile, Strategy.parse("cycles-5.0"), 512, 7, threads=1)
    mask = a.mask
    for r in (a, b):
        assert np.array_equal(r.mask, mask)
    means = [r.batches[mask].mean(axis=0) for r in (a, b)]                  # (16, 3) image means per batch
    d = means[0].mean(axis=0) - means[1].mean(axis=0)
    se = np.sqrt(sum(m.var(axis=0, ddof=1) / len(m) for m in means))
    assert np.all(np.abs(d[:2]) < 4 * se[:2]), (d, se)


@needs_cycles
def test_estimate_point_is_the_pixel_through_the_point():
    """The point estimate (a 5 x 5 camera whose middle ray hits the point) on a fully lit plane: Color."""
    est = cycles.estimate_point(edited_scene(occluders=False), parse_profile("cycles-burley:color=0.6,radius=0.5,scale=1"),
                                None, (0.3, -0.2, 0.0), 256, 0)
    np.testing.assert_allclose(est.value, 0.6, rtol=3e-6)


@needs_cycles
def test_a_point_estimate_on_a_mesh_is_our_models():
    """`estimate --impl cycles --at` on a mesh object (a face centre of the built-in crease): Cycles and the
    fast path's `cycles-5.0` within 4 standard errors of their difference. Null, measured on 20 other
    seeds (docs/measured/cycles-mesh-point-null.py): z has sd 0.53 (the stated errors are conservative
    here), max |z| 1.27, 0 of 20 fail the rule. Power: Color 0.7 against the model's 0.8 is 12% dark,
    about 8 standard errors, and fails it."""
    from impl_numpy.render import estimate_point as fast_estimate
    from reference.strategy import Strategy

    scene = load_scene("crease")
    point = scene.object.vertices[scene.object.faces[0]].mean(axis=0)
    model = fast_estimate(scene, parse_profile("cycles-burley:color=0.8,radius=1,scale=0.1"),
                          Strategy.parse("cycles-5.0"), point, 4096, 1)

    def agrees(spec):
        est = cycles.estimate_point(scene, parse_profile(spec), None, point, 1024, 1)
        return bool(np.all(np.abs(est.value - model.value) < 4 * np.hypot(est.stderr, model.stderr)))

    assert agrees("cycles-burley:color=0.8,radius=1,scale=0.1")
    assert not agrees("cycles-burley:color=0.7,radius=1,scale=0.1")


@needs_cycles
def test_the_exported_blend_renders_the_scene(tmp_path):
    """`export` writes a .blend that Blender opens and renders as the harness does: Color / pi on the lit
    plane (Cycles' own value, before the harness's pi)."""
    import subprocess

    path = tmp_path / "plane.blend"
    cycles.export_blend(edited_scene(occluders=False), parse_profile("cycles-burley:color=0.6,radius=0.5,scale=1"), path, 16)
    script = (f"import bpy, numpy; bpy.ops.wm.open_mainfile(filepath={str(path)!r}); s = bpy.context.scene; "
              f"s.render.filepath = {str(tmp_path / 'r.exr')!r}; bpy.ops.render.render(write_still=True); "
              f"i = bpy.data.images.load({str(tmp_path / 'r.exr')!r}); "
              "p = numpy.array(i.pixels[:]).reshape(-1, 4)[:, :3]; print('RANGE', p.min(), p.max())")
    cmd = install.child_command()
    out = subprocess.run([cmd[0], "-S", "-c", f"import sys; sys.path.insert(0, {str(install.bpy_dir())!r}); {script}"],
                         capture_output=True, text=True, check=True).stdout
    lo, hi = (float(x) for x in out.split("RANGE")[1].split())
    assert lo == pytest.approx(0.6 / math.pi, rel=3e-6) and hi == pytest.approx(0.6 / math.pi, rel=3e-6)


def test_a_suite_marks_what_cycles_cannot_render_not_applicable():
    from suites.suite import parse_suite

    suite = parse_suite({"name": "t", "groups": [{
        "scenes": ["plane"], "implementations": ["cycles", "embree"], "profiles": ["skin", GREY],
        "strategies": ["mis-pbrt/mis/all", "cycles-5.0"], "spp": [32]}]})
    cycles_jobs = [j for j in suite.jobs if j.impl == "cycles"]
    assert [(j.profile, j.strategy) for j in cycles_jobs] == [(GREY, "cycles-disk")]
    assert sorted((j.profile, j.strategy) for j in suite.jobs if j.impl == "embree") == [
        (GREY, "cycles-5.0"), (GREY, "mis-pbrt/mis/all"), ("skin", "mis-pbrt/mis/all")]
    assert suite.not_applicable == ("cycles × skin: not a Cycles Subsurface Scattering node (cycles-burley:...)",
                                    "cycles-5.0 × skin: not a Cycles Subsurface Scattering node (cycles-burley:...)")


@needs_cycles
def test_a_cycles_job_runs_in_the_worker():
    from suites.suite import parse_suite
    from suites.worker import render_job

    suite = parse_suite({"name": "t", "resolution": [16, 16], "groups": [{
        "scenes": ["slab"], "implementations": ["cycles"], "profiles": [GREY], "strategies": ["mis-pbrt/mis/all"],
        "spp": [32]}]})
    result = render_job(suite.jobs[0], threads=1)
    check_result("cycles", result, (16, 16))
    assert result.batches.shape == (16, 16, 16, 3)


@needs_cycles
def test_cycles_renders_a_mesh_object_as_our_model_does():
    """A mesh object (the built-in crease, 16 x 16 px) goes to Cycles as its own triangles and Cycles' alpha
    gives the pixels that see it: they are the fast path's, and real Cycles and `cycles-5.0` agree as on
    the slab (image means within 4 standard errors of their difference). Null, measured on 16 other seeds
    (docs/measured/cycles-mesh-null.py): z has sd 1.03, max |z| 1.77, 0 of 16 seeds fail the rule. Power:
    a Cycles node of Color 0.7 against the model's 0.8 (12% dark, about 50 standard errors) fails it."""
    from impl_numpy.render import render as fast_render
    from reference.strategy import Strategy

    scene = load_scene("crease").with_resolution((16, 16))
    spec = "cycles-burley:color=0.8,radius=1,scale=0.1"
    b = fast_render(scene, parse_profile(spec), Strategy.parse("cycles-5.0"), 512, 3, threads=1)

    def agrees(cycles_spec):
        a = cycles.render(scene, parse_profile(cycles_spec), None, 256, 3, threads=1)
        assert (a.mask != b.mask).sum() <= 2, "coverage differs beyond silhouette pixels"
        mask = a.mask & b.mask
        means = [r.batches[mask].mean(axis=0) for r in (a, b)]              # (16, 3) image means per batch
        d = means[0].mean(axis=0) - means[1].mean(axis=0)
        se = np.sqrt(sum(m.var(axis=0, ddof=1) / len(m) for m in means))
        return bool(np.all(np.abs(d) < 4 * se))

    assert agrees(spec)
    assert not agrees("cycles-burley:color=0.7,radius=1,scale=0.1")
