"""Variant selection: a broken or missing libLLVM is probed in a subprocess and the choice falls back."""

import os
import subprocess
import sys

import pytest

from impl_mitsuba.variant import FALLBACK, LIBLLVM_ENV, probe_variant, select_variant

DEBIAN_LLVM15 = "/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1"  # aborts the process at the first kernel


def test_bogus_libllvm_falls_back_to_scalar(tmp_path):
    """A libLLVM path that does not exist, and one that is not a library: the probes fail, we get scalar_rgb."""
    junk = tmp_path / "libLLVM-junk.so"
    junk.write_text("not a shared library")
    paths = ["/nonexistent/libLLVM-bogus.so", str(junk)]
    if os.path.exists(DEBIAN_LLVM15):
        paths.append(DEBIAN_LLVM15)
    variant, reason, libllvm = select_variant(("cuda_ad_rgb", "llvm_ad_rgb"), libllvm_paths=paths)
    assert (variant, libllvm) == (FALLBACK, None)
    for path in paths:
        assert path in reason


def test_probe_survives_an_aborting_libllvm():
    """Debian's LLVM 15 aborts (SIGABRT) at the first kernel: the probe reports it instead of dying."""
    if not os.path.exists(DEBIAN_LLVM15):
        pytest.skip("no libLLVM 15 on this machine")
    ok, detail = probe_variant("llvm_ad_rgb", DEBIAN_LLVM15)
    assert not ok and detail


def test_bogus_env_path_is_tried_first_and_the_process_survives():
    """With DRJIT_LIBLLVM_PATH bogus, choose_variant in a fresh process still ends with a working variant."""
    env = dict(os.environ, **{LIBLLVM_ENV: "/nonexistent/libLLVM-bogus.so"})
    env.pop("BSSRDF_MITSUBA_VARIANT", None)
    code = ("from impl_mitsuba.variant import choose_variant, libllvm_candidates\n"
            "print(libllvm_candidates()[0]); v, r = choose_variant(); print(v); print(r)\n"
            "import drjit as dr, mitsuba as mi; print(dr.sum(dr.arange(mi.Float, 4))[0] if v != 'scalar_rgb' else 6)")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    first, variant, reason, check = proc.stdout.strip().splitlines()[-4:]
    assert first == "/nonexistent/libLLVM-bogus.so"
    assert variant in ("cuda_ad_rgb", "llvm_ad_rgb", FALLBACK)
    assert "/nonexistent/libLLVM-bogus.so" in reason or variant == "cuda_ad_rgb"
    assert float(check) == 6


def test_scalar_fallback_renders_the_same_ground_truth(tmp_path):
    """scalar_rgb (forced, in a subprocess) and the JIT variant agree on a tiny sphere within noise.

    z-test per pixel of channel 0 (grey medium), Šidák-corrected over the seen
    pixels at a family-wise false-positive rate of 1e-3. Catches a scalar path
    that traces other rays or reuses random numbers.
    """
    import numpy as np

    from metrics.sidak import sidak_z

    from impl_mitsuba.ground_truth import render_ground_truth
    from impl_mitsuba.medium import parse_medium
    from bssrdf_api.exr import read_exr
    from bssrdf_api.scene import parse_scene

    scene_text = (
        'name = "tiny"\n[object]\nshape = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\n'
        '[[lights]]\ntype = "directional"\ndirection = [0.6, 0.0, 0.8]\nirradiance = [1.0, 1.0, 1.0]\n'
        '[camera]\ntype = "orthographic"\norigin = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n'
        'up = [0.0, 1.0, 0.0]\nwidth = 2.4\nresolution = [5, 5]\n')
    path = tmp_path / "tiny.toml"
    path.write_text(scene_text)
    out = tmp_path / "scalar.exr"
    env = dict(os.environ, BSSRDF_MITSUBA_VARIANT=FALLBACK)
    bench = os.path.join(os.path.dirname(sys.executable), "bssrdf-bench")
    proc = subprocess.run([bench, "ground-truth", "--scene", str(path), "--medium", "sigma_t=10,albedo=0.8",
                           "--spp", "64", "--out", str(out), "--no-cache"], env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    channels, meta = read_exr(out)
    assert meta["variant"] == FALLBACK
    import tomllib
    jit = render_ground_truth(parse_scene(tomllib.loads(scene_text)), parse_medium("sigma_t=10,albedo=0.8"), 1024, 1,
                              cache_dir=None)
    seen = jit.mask & (channels["mask"] > 0.5)
    var = channels["var.R"] + jit.var[..., 0]
    dark = seen & (var == 0)  # unlit in both: exactly zero in both
    assert np.all(channels["R"][dark] == 0) and np.all(jit.mean[..., 0][dark] == 0)
    seen &= var > 0
    z = (channels["R"][seen] - jit.mean[..., 0][seen]) / np.sqrt(var[seen])
    assert seen.sum() >= 5
    assert np.all(np.abs(z) < sidak_z(1e-3, int(seen.sum()))), z
