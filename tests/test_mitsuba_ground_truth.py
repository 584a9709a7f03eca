"""Ground truth: single scattering against its closed form, the cache, and the command's EXR."""

import math
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from impl_mitsuba.ground_truth import render_ground_truth
from impl_mitsuba.medium import parse_medium
from bssrdf_api.exr import read_exr
from bssrdf_api.scene import parse_scene
from metrics.sidak import sidak_z
from tests.procs import cpu_seconds
from tests.scenes import sphere_toml

BENCH = str(Path(sys.executable).with_name("bssrdf-bench"))


def _slab(thickness, light):
    return parse_scene({
        "name": "single-scatter-slab",
        "object": {"shape": "box", "min": [-3.0, -3.0, -thickness], "max": [3.0, 3.0, 0.0]},
        "lights": [{"type": "directional", "direction": light.tolist(), "irradiance": [1.0, 1.0, 1.0]}],
        "camera": {"type": "orthographic", "origin": [0.0, 0.0, 1.0], "target": [0.0, 0.0, 0.0],
                   "up": [0.0, 1.0, 0.0], "width": 0.5, "resolution": [8, 8]},
    })


def single_scatter_reflection(medium, thickness, mu_i):
    """Radiance leaving an index-matched slab straight up, one scattering event, light at cos mu_i.

    L = E sigma_s p(cos theta) (1 - exp(-sigma_t t (1/mu_i + 1))) / (sigma_t (1/mu_i + 1)),
    cos theta = -mu_i between the light's travel direction and +z, HG phase
    p = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos theta)^(3/2)).
    """
    g, k = medium.g, 1.0 / mu_i + 1.0
    phase = (1 - g * g) / (4 * math.pi * (1 + g * g + 2 * g * mu_i) ** 1.5)
    sigma_s = medium.albedo * medium.sigma_t
    return sigma_s * phase * -np.expm1(-medium.sigma_t * thickness * k) / (medium.sigma_t * k)


def test_single_scattering_in_a_thin_slab_matches_the_closed_form():
    """max_depth = 2 in a slab of optical depth 1-2, HG g = 0.3, light at 40 degrees: image mean vs closed form.

    Per channel |mean - exact| < z * stderr with z for a two-sided 1e-3 Šidák-
    corrected over the 3 channels (fixed seed). Catches a wrong sigma_t scale,
    albedo, phase asymmetry sign, light direction sign or a missing 1/(4 pi).
    """
    medium = parse_medium("sigma_t=20:30:40,albedo=0.9:0.8:0.7,g=0.3")
    theta = math.radians(40.0)
    light = np.array([math.sin(theta), 0.0, math.cos(theta)])
    result = render_ground_truth(_slab(0.05, light), medium, 2048, 0, cache_dir=None, max_depth=2)
    n = result.mean.shape[0] * result.mean.shape[1]
    mean = result.mean.reshape(n, 3).mean(axis=0)
    stderr = np.sqrt(result.var.reshape(n, 3).sum(axis=0)) / n
    exact = single_scatter_reflection(medium, 0.05, math.cos(theta))
    assert np.all(stderr < 0.01 * exact)  # power: a 3% error would be seen
    z = sidak_z(1e-3, 3)
    assert np.all(np.abs(mean - exact) < z * stderr), (mean, exact, stderr)


def _sphere(res=8):
    return parse_scene(tomllib.loads(sphere_toml(res, (0.6, 0.0, 0.8), "tiny-sphere")))


def test_cache_hit_and_invalidation_by_scene_medium_and_spp(tmp_path):
    """Same inputs: the cached image comes back bit for bit; any change of scene, medium or spp renders anew."""
    medium = parse_medium("sigma_t=10,albedo=0.9")
    first = render_ground_truth(_sphere(), medium, 4, 0, cache_dir=tmp_path)
    again = render_ground_truth(_sphere(), medium, 4, 0, cache_dir=tmp_path)
    assert (first.extra["cache"], again.extra["cache"]) == ("miss", "hit")
    np.testing.assert_array_equal(again.mean, first.mean)
    np.testing.assert_array_equal(again.var, first.var)
    np.testing.assert_array_equal(again.mask, first.mask)
    changed = [(_sphere(6), medium, 4), (_sphere(), parse_medium("sigma_t=10,albedo=0.8"), 4),
               (_sphere(), parse_medium("sigma_t=10,albedo=0.9,g=0.1"), 4), (_sphere(), medium, 8),
               (_sphere().translated([0.0, 0.0, 1e-3]), medium, 4)]
    for scene, med, spp in changed:
        assert render_ground_truth(scene, med, spp, 0, cache_dir=tmp_path).extra["cache"] == "miss"
    assert len(list(tmp_path.glob("*.exr"))) == 1 + len(changed)
    path = next(tmp_path.glob("*.exr"))
    path.write_bytes(b"truncated")  # a corrupt entry is rendered again, not trusted
    results = [render_ground_truth(s, m, p, 0, cache_dir=tmp_path).extra["cache"]
               for s, m, p in [(_sphere(), medium, 4)] + changed]
    assert results.count("miss") == 1


def test_command_writes_exr_with_channels_and_metadata(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(sphere_toml(8, (0.6, 0.0, 0.8), "tiny-sphere"))
    out = tmp_path / "gt.exr"
    cmd = [BENCH, "ground-truth", "--scene", str(scene), "--medium", "sigma_t=10,albedo=0.9", "--spp", "4",
           "--out", str(out), "--cache-dir", str(tmp_path / "cache")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "cache miss" in proc.stdout
    channels, meta = read_exr(out)
    assert set(channels) == {"R", "G", "B", "var.R", "var.G", "var.B", "mask"}
    assert meta["spp"] == 4 and meta["medium"] == parse_medium("sigma_t=10,albedo=0.9").spec
    assert {"scene_digest", "variant", "variant_reason", "versions"} <= set(meta)
    assert "cache hit" in subprocess.run(cmd, capture_output=True, text=True, timeout=300).stdout


def _wait_for_cpu_seconds(pid, seconds, timeout=120.0):
    """Until process `pid` has used `seconds` of CPU time (user + system, from /proc)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cpu_seconds(pid) >= seconds:
            return
        time.sleep(0.1)
    raise TimeoutError(f"process {pid} used less than {seconds} s of CPU in {timeout} s")


def test_ctrl_c_leaves_no_file(tmp_path):
    """SIGINT during a long render: exit 130, neither the output nor a cache entry nor a temp file beside it."""
    out = tmp_path / "out" / "gt.exr"
    out.parent.mkdir()  # --out names a file in a folder that exists (a missing one is refused, exit 2)
    cache = tmp_path / "cache"
    proc = subprocess.Popen([BENCH, "ground-truth", "--scene", "sphere", "--medium", "sigma_t=20,albedo=0.99",
                             "--spp", "100000", "--out", str(out), "--cache-dir", str(cache)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_cpu_seconds(proc.pid, 4.0)  # past its imports (~1.5 s of CPU), however loaded the machine
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert not out.exists() and not any(out.parent.iterdir())
    assert not cache.exists() or not any(cache.iterdir())


def test_high_albedo_samples_are_bounded():
    """Albedo 0.99 on the plane: no single sample exceeds E / (4 pi (1 - albedo)), the bound without roulette.

    Each next-event contribution is at most albedo^n E / (4 pi) (isotropic phase,
    transmittance <= 1), so without Russian roulette a sample is below the sum
    of the series. Mitsuba's default roulette (survival capped at 0.95) breaks
    the bound by 10-1000x within ~10^5 samples here (infinite variance), which
    this catches. Deterministic given the seed.
    """
    import mitsuba as mi

    from impl_mitsuba.ground_truth import trace_jit
    from impl_mitsuba.scene_dict import build_scene_dict
    from impl_mitsuba.variant import choose_variant
    from bssrdf_api.camera import orthographic_rays
    from bssrdf_api.scene import load_scene

    variant, _ = choose_variant()
    if variant.startswith("scalar"):
        import pytest
        pytest.skip("needs a JIT variant for 2^18 samples")
    scene, medium = load_scene("plane").with_resolution((32, 32)), parse_medium("sigma_t=20,albedo=0.99")
    origins, direction = orthographic_rays(scene.camera)
    mi_scene = mi.load_dict(build_scene_dict(scene, medium))
    samples = trace_jit(mi_scene, origins.reshape(-1, 3), direction, 256, 7)
    assert samples.max() <= 1.0 / (4 * math.pi * (1 - 0.99)), samples.max()
