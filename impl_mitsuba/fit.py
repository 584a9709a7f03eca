"""Fit a sum-of-Gaussians profile to a medium's edge-spread function.

The plane scene (a half-space lit at normal incidence, shadowed over x < 0)
rendered by volpath gives, per column at signed distance x from the shadow
edge, the outgoing radiance: the edge-spread function. The scene does not
change along y, so the ground truth renders it as one row of pixel centres
(`impl_mitsuba.strip`) with ``rows x spp`` samples per pixel, the samples that
``rows`` independent rows averaged together would have. The BSSRDF's value there is
L(x) = sum_k w_k H_k(x) (SPEC §1, E = 1), and the ground-truth pixel is L/pi, so

    pi * ESF(x_j)  ~  sum_k w[k, c] H_k(x_j),    w >= 0

solved per channel by NNLS (scipy.optimize.nnls) on rows weighted by
1 / sigma_j, over a ladder of variances spaced by a factor 2, with the
truncated half-plane integrals H_k of `impl_mitsuba.esf` as the basis. The
fitted profile therefore reproduces L, not L/pi.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from impl_mitsuba.esf import esf_basis
from impl_mitsuba.ground_truth import render_ground_truth
from impl_mitsuba.halfspace import transport_length
from impl_mitsuba.strip import marginal
from bssrdf_api.camera import orthographic_rays
from reference.lobes import GAUSSIAN_RM_FACTOR
from bssrdf_api.errors import InputError
from bssrdf_api.scene import load_scene, parse_scene

VIEW_LENGTHS = 6.0      # the fit view spans +- 6 transport lengths about the edge (at least the plane's own view)
LADDER_RATIO = 2.0      # successive variances
NOISE_FLOOR_QUANTILE = 0.1  # sigma_j is floored at this quantile of the non-zero sigmas
WEIGHT_EPS = 1e-12          # weights below this fraction of a channel's total are dropped (round-off)


@dataclass
class ProfileFit:
    """Per-channel NNLS fit of the ESF."""

    variances: np.ndarray  # (K,) the ladder
    weights: np.ndarray    # (K, 3)
    x: np.ndarray          # (n,) signed distances of the columns
    data: np.ndarray       # (n, 3) pi * ESF
    sigma: np.ndarray      # (n, 3) its standard error (floored)
    model: np.ndarray      # (n, 3)

    @property
    def chi2_per_dof(self) -> np.ndarray:
        """sum((model - data) / sigma)^2 / (n - active lobes), per channel (~1 when the fit is within noise).

        n counts the columns where data or model is non-zero (columns deep in
        the shadow, zero in both, carry no information).
        """
        informative = (self.data != 0) | (self.model != 0)
        dof = np.maximum(informative.sum(axis=0) - np.count_nonzero(self.weights > 0, axis=0), 1)
        return (((self.model - self.data) / self.sigma) ** 2).sum(axis=0) / dof

    @property
    def rms_residual(self) -> np.ndarray:
        return np.sqrt(np.mean((self.model - self.data) ** 2, axis=0))

    @property
    def rms_noise(self) -> np.ndarray:
        return np.sqrt(np.mean(self.sigma**2, axis=0))


def variance_ladder(v_min: float, v_max: float, ratio: float = LADDER_RATIO) -> np.ndarray:
    """v_min * ratio^i up to the first value >= v_max."""
    n = max(1, math.ceil(math.log(v_max / v_min) / math.log(ratio) - 1e-9) + 1)
    return v_min * ratio ** np.arange(n)


def fit_esf(x, data, sigma, variances) -> ProfileFit:
    """NNLS fit of ``data (n, 3) ~ esf_basis(variances, x) @ w`` with row weights 1 / sigma.

    Parameters
    ----------
    x : (n,) signed distances from the edge, > 0 lit.
    data : (n, 3) the edge-spread function times pi.
    sigma : (n, 3) standard errors of `data` (> 0).
    variances : (K,) the ladder.
    """
    x, data, sigma = np.asarray(x, float), np.asarray(data, float), np.asarray(sigma, float)
    basis = esf_basis(variances, x)
    weights = np.zeros((len(variances), data.shape[1]))
    for c in range(data.shape[1]):
        weights[:, c], _ = nnls(basis / sigma[:, c:c + 1], data[:, c] / sigma[:, c], maxiter=50 * len(variances))
    weights[weights < WEIGHT_EPS * weights.sum(axis=0)] = 0.0  # round-off, not lobes
    return ProfileFit(np.asarray(variances, float), weights, x, data, sigma, basis @ weights)


def fit_scene(medium, columns: int = 256):
    """The plane scene, one row of `columns` pixels, with a view wide enough for `medium`'s edge-spread function."""
    plane = load_scene("plane")
    data = json.loads(json.dumps(plane.canonical))
    length, _ = transport_length(medium)
    data["camera"]["width"] = max(plane.camera.width, 2.0 * VIEW_LENGTHS * length)
    data["camera"]["resolution"] = [columns, 1]
    data["name"] = "plane-fit"
    return parse_scene(data, source="plane (fit view)")


def esf_from_render(scene, result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns' signed distance from the shadow edge, pi * ESF and its floored standard error.

    The rows a render holds (its independent ones: `impl_mitsuba.strip.marginal`) are averaged.
    """
    origins, _ = orthographic_rays(scene.camera)
    edge = max(float(np.max(r.corners[:, 0])) for r in scene.occluders)
    x = origins[0, :, 0] - edge
    mean, var, _ = marginal(result)
    data = math.pi * mean.mean(axis=0)
    sigma = math.pi * np.sqrt(var.sum(axis=0)) / mean.shape[0]
    positive = sigma[sigma > 0]
    floor = np.quantile(positive, NOISE_FLOOR_QUANTILE) if positive.size else 1e-12
    return x, data, np.maximum(sigma, floor)


def default_ladder(scene, medium) -> np.ndarray:
    """From (a quarter pixel)^2 or (mean free path / 4)^2 up to Rm = the view's half width."""
    pixel = scene.camera.width / scene.camera.resolution[0]
    v_min = min(0.25 * pixel, 0.25 * float(np.min(medium.mean_free_path))) ** 2
    v_max = (0.5 * scene.camera.width) ** 2 / GAUSSIAN_RM_FACTOR
    return variance_ladder(v_min, v_max)


def fit_medium(medium, spp, seed, cache_dir="default", columns=256, rows=4, roulette="auto", progress=False):
    """Render the plane's ground truth for `medium` and fit its edge-spread function.

    Returns
    -------
    fit : ProfileFit
    scene : bssrdf_api.scene.Scene
        The plane with the fit's view (`fit_scene`).
    result : bssrdf_api.results.RenderResult
        The ground truth it was fitted to.
    """
    if columns < 8 or rows < 1:
        raise InputError("--columns/--rows", f"need columns >= 8 and rows >= 1, got {columns}, {rows}")
    scene = fit_scene(medium, columns)
    result = render_ground_truth(scene, medium, spp * rows, seed, progress=progress, cache_dir=cache_dir,
                                 roulette=roulette)
    x, data, sigma = esf_from_render(scene, result)
    return fit_esf(x, data, sigma, default_ladder(scene, medium)), scene, result


def profile_toml(fit: ProfileFit, name: str, comments: list[str]) -> str:
    """A profile file that `reference.profile.parse_profile` reads (lobes with a weight only)."""
    if not np.any(fit.weights > 0):
        raise InputError("--medium", "the fitted profile is zero everywhere (no light leaves the medium)")
    lines = [f"# {c}" for c in comments] + [f"name = {json.dumps(name)}", ""]
    for v, w in zip(fit.variances, fit.weights):
        if np.any(w > 0):
            lines += ["[[lobes]]", 'type = "gaussian"', f"v = {float(v)!r}",
                      f"weights = [{', '.join(repr(float(x)) for x in w)}]", ""]
    return "\n".join(lines)
