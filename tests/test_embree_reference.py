"""The embree implementation against the reference, pixel by pixel, on the four scene families.

Two independent implementations (analytic shapes in float64 vs. Embree meshes
in float32, separate estimator code) render 16 x 16 crops of plane, sphere,
corner and slab with four strategies; both are unbiased for the same image
(axis `normal` shares its bias at the cube's edges), so for every pixel and
channel z = (embree - reference) / sqrt(var_embree + var_reference) ~ N(0, 1).

Two families of tests, each Šidák-corrected to a false-positive rate of 5e-4
(1e-3 in all):
- per pixel: catches a local disagreement (an edge, a shadow, a face);
- per (scene, strategy, channel), pooled over the pixels, sum(e - r) /
  sqrt(sum(var)): catches a global scale error.

Power: with 1024 samples per pixel on each side the pooled relative standard
error is 0.05 - 0.6 % (measured), so a pdf wrong by 2 % moves the pooled
statistics by 3.5 to 40 standard errors against a threshold of ~4.3: the
axis-`normal` cases alone reject it with probability ~1 (asserted below).
The variance carries a floor of 1e-6 of the value (float32 resolution).
"""

from __future__ import annotations


import numpy as np
import pytest
from scipy import stats

from impl_numpy.render import render as embree_render
from reference.profile import parse_profile
from reference.render import render as reference_render
from reference.strategy import Strategy
from bssrdf_api.scene import load_scene
from metrics.sidak import sidak_level

ALPHA = 1e-3
SPP = 1024
SEED = 5
PROFILE = "gaussian:v=0.01"
# Variance floor, relative to the value: float32 hit points resolve it to ~1e-7,
# and a flat evenly lit face under axis `normal` gives zero-variance estimates.
RESOLUTION = 1e-6
SCENES = ("plane", "sphere", "corner", "slab")
STRATEGIES = ("mis-uniform/mis/all", "mis-pbrt/single/uniform-one", "normal/mis/reservoir-4", "uniform-disk")


def crop(name: str, pixels: int = 16):
    """A built-in scene with its camera's resolution lowered to pixels x pixels (same view)."""
    return load_scene(name).with_resolution((pixels, pixels))


def renders(render, seed):
    profile = parse_profile(PROFILE)
    return {(s, k): render(crop(s), profile, Strategy.parse(k), SPP, seed) for s in SCENES for k in STRATEGIES}


@pytest.fixture(scope="module")
def reference_images():
    return renders(reference_render, SEED)


def disagreement(embree, reference) -> tuple[float, float, float]:
    """(min per-pixel p-value, min pooled p-value, their Šidák levels) over every case."""
    pixel_p, pooled_p = [], []
    for key, ref in reference.items():
        emb = embree[key]
        assert np.array_equal(emb.mask, ref.mask), f"{key}: masks differ"
        m = emb.mask
        diff = (emb.mean - ref.mean)[m]
        var = (emb.var + ref.var)[m] + (RESOLUTION * ref.mean[m]) ** 2
        assert np.all(diff[var == 0] == 0), f"{key}: zero-variance pixels differ"
        live = var > 0
        pixel_p.append(2 * stats.norm.sf(np.abs(diff[live]) / np.sqrt(var[live])))
        pooled = np.where(live, diff, 0).sum(axis=0) / np.sqrt(var.sum(axis=0))
        pooled_p.append(2 * stats.norm.sf(np.abs(pooled[var.sum(axis=0) > 0])))
    pixel_p, pooled_p = np.concatenate(pixel_p), np.concatenate(pooled_p)
    half = ALPHA / 2
    return pixel_p.min(), pooled_p.min(), sidak_level(half, pixel_p.size), sidak_level(half, pooled_p.size)


def test_embree_agrees_with_the_reference_per_pixel(reference_images):
    """False-positive rate 1e-3 over both families; catches local (per-pixel) and global (pooled) bias."""
    pixel, pooled, pixel_level, pooled_level = disagreement(renders(embree_render, SEED + 1), reference_images)
    assert pixel >= pixel_level, f"a pixel disagrees: p = {pixel:.2e} < {pixel_level:.2e}"
    assert pooled >= pooled_level, f"an image disagrees: p = {pooled:.2e} < {pooled_level:.2e}"


def test_a_pdf_wrong_by_2_percent_is_caught(reference_images, wrong_pdf):
    """The same test must reject an implementation whose pdf is 2 % too large (power > 0.9999)."""
    pixel, pooled, pixel_level, pooled_level = disagreement(renders(embree_render, SEED + 1), reference_images)
    assert pixel < pixel_level or pooled < pooled_level
