"""Peer strategies: the disk-probe estimators that pbrt-v3, Cycles 2.8 and appleseed ship (issue 8).

Each reproduces its renderer's sampling and weighting choices (docs/peers.md,
with the source file, function and commit of every formula) applied to the
SPEC §1 integrand f_c(x) = R_c(|x-P|) E_c(x), so that what they compute
differs from L_c(P) only by their estimator's own deviation. All three are
biased by construction:

- pbrt-v3: per-channel r_max and a pdf without the 1[|x-P| < r_max] cut (darker);
- cycles-2.8: a lobe denominator at the chosen axis's radius without the cut
  (darker), and Burley's pdf and eval as radial densities (brighter off-plane);
- appleseed: one shared Rmax and a 1/0.999 scale on every lobe's pdf (<= 0.1% darker).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from reference.frame import cycles_basis, orthonormal_basis
from reference.lighting import irradiance
from reference.lobes import BurleyLobe, GaussianLobe
from reference.probe import choose_index, kept_hits, lobe_integrand, probe_crossings, sample_radii, select_hits
from reference.profile import Profile
from bssrdf_api.errors import InputError

# All three split the axes 1/2 (N), 1/4 (T), 1/4 (B).
PEER_AXIS_PMF = np.array([0.5, 0.25, 0.25])
# pbrt-v3 bssrdf.cpp Sample_Sp: rMax = Sample_Sr(ch, 0.999f).
PBRT_RMAX_QUANTILE = 0.999
# appleseed gaussianbssrdf.cpp: RmaxFactor^2 = -2 ln(1 - 0.999).
APPLESEED_RMAX2_CONSTANT = -2.0 * math.log(1.0 - 0.999)
# Cycles bssrdf.h: BURLEY_TRUNCATE_CDF, the mass of the radial Burley profile below 16 d.
CYCLES_BURLEY_TRUNCATE_CDF = 0.9963790093708328


def peer_contributions(scene, profile: Profile, peer: str, p, n, spp: int, rng) -> np.ndarray:
    """Per-sample sums at point `p` with normal `n` for a named peer, shape (spp, 3)."""
    return {"pbrt-v3": pbrt_v3, "cycles-2.8": cycles_28, "appleseed": appleseed, "cycles-5.0": cycles_50,
            "cycles-5.0-area": cycles_50_area, "cycles-5.0-area-cut": cycles_50_area_cut}[peer](
        scene, profile, np.asarray(p, dtype=np.float64), np.asarray(n, dtype=np.float64), spp, rng)


def _frame(n, basis):
    t, b = basis(n)
    return np.stack([n, t, b])


def _radii_and_cosines(frame, p, hits, normals):
    """r_a(x), the distance from each axis line, and |a . n(x)|: shapes (spp, hits, 3)."""
    offset = hits - p
    along = offset @ frame.T
    r = np.linalg.norm(offset[..., None, :] - along[..., None] * frame, axis=-1)
    return r, np.abs(normals @ frame.T)


def _ratio(numerator, density, valid):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((valid & (density > 0))[..., None], numerator / density[..., None], 0.0)


# --- pbrt-v3 -----------------------------------------------------------------------------------

def pbrt_channel_rmax(profile: Profile) -> np.ndarray:
    """r_max per channel: the 0.999 quantile of the channel's untruncated radial CDF (NaN if empty)."""
    totals = profile.weights.sum(axis=0)
    out = np.full(3, np.nan)
    for c in np.nonzero(totals > 0)[0]:
        cdf = lambda r: sum(w * float(lobe.cdf_plane(r)) for lobe, w in zip(profile.lobes, profile.weights[:, c]))
        hi = max(lobe.warp_plane(PBRT_RMAX_QUANTILE) for lobe in profile.lobes)
        out[c] = optimize.brentq(lambda r: cdf(r) / totals[c] - PBRT_RMAX_QUANTILE, 0.0, float(hi) * 1.01,
                                 xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return out


def pbrt_v3(scene, profile, p, n, spp, rng):
    """pbrt-v3 SeparableBSSRDF::Sample_Sp / Pdf_Sp (src/core/bssrdf.cpp, mmp/pbrt-v3 a05eb56).

    Axis 1/2, 1/4, 1/4; channel uniform (1/3); r from the channel's untruncated
    profile, lost when r > r_max(ch); one hit chosen uniformly, x n_found;
    pdf = sum_a pi_a |a.n| sum_ch (1/3) pdf_ch(r_a), untruncated and uncut.
    """
    frame = _frame(n, orthonormal_basis)
    totals = profile.weights.sum(axis=0)
    rmax = pbrt_channel_rmax(profile)
    u = rng.random((spp, 5))
    axis = choose_index(PEER_AXIS_PMF, u[:, 0])
    channel = np.minimum((u[:, 1] * 3).astype(int), 2)
    lobe = np.zeros(spp, dtype=int)
    for c in range(3):
        rows = channel == c
        if totals[c] > 0:
            lobe[rows] = choose_index(profile.weights[:, c], u[rows, 2])
    r = sample_radii(profile.lobes, lobe, u[:, 3], lambda lobe_k, x: lobe_k.warp_plane(x))
    reach = np.nan_to_num(rmax[channel], nan=0.0)
    kept = r <= reach
    half = np.sqrt(np.maximum(reach**2 - r**2, 0.0))
    hits, normals, valid = probe_crossings(scene, frame, p, axis, np.where(kept, r, 0.0),
                                           2.0 * np.pi * u[:, 4], half)
    valid &= kept[:, None]
    f = lobe_integrand(scene, profile, p, hits, normals, valid).sum(axis=2)
    r_a, cos_a = _radii_and_cosines(frame, p, hits, normals)
    lobe_area = np.stack([lobe_k.R(r_a) for lobe_k in profile.lobes], axis=-1)           # (spp, h, 3, K)
    with np.errstate(invalid="ignore", divide="ignore"):
        channel_pdf = np.where(totals > 0, (lobe_area @ profile.weights) / totals, 0.0)  # (spp, h, 3a, 3c)
    pdf = np.einsum("a,sha,shac->sh", PEER_AXIS_PMF, cos_a, channel_pdf) / 3.0
    return select_hits(_ratio(f, pdf, valid), valid, "uniform-one", rng.random(valid.shape))


# --- Cycles 2.8 --------------------------------------------------------------------------------

def cycles_kernel(lobe, r) -> tuple[np.ndarray, np.ndarray]:
    """Cycles' `bssrdf_eval` and `bssrdf_pdf` for one lobe (kernel/closure/bssrdf.h, Blender 2.8x).

    Gaussian and cubic are area densities; Burley's are radial (2 pi r R(r)).
    """
    r = np.asarray(r, dtype=np.float64)
    inside = r < lobe.rm
    if isinstance(lobe, BurleyLobe):
        radial = (np.exp(-r / lobe.d) + np.exp(-r / (3.0 * lobe.d))) / (4.0 * lobe.d)
        value = np.where(inside, radial, 0.0)
        return value, value / CYCLES_BURLEY_TRUNCATE_CDF
    value = np.where(inside, lobe.R(r), 0.0)
    if isinstance(lobe, GaussianLobe):
        return value, value / -math.expm1(-0.5 * 12.46)
    return value, value


def cycles_28(scene, profile, p, n, spp, rng, q=None, kernel=None, cut=False, resample=False):
    """Cycles 2.8 subsurface_scatter_disk / subsurface_scatter_eval (kernel_subsurface.h).

    Frame make_orthonormals(Ng); axis 1/2, 1/4, 1/4; closure (our lobe) by its mean
    weight; r from the lobe truncated at its Rm; each of <= 4 hits weighted by
    sum_k w K_k(d) / sum_k q_k K_k(r) x pi_a |a.n| / sum_b (pi_b |b.n|)^2 (power
    heuristic on the axis pick alone); r is the sampled radius, for every lobe. With `resample`
    (Cycles 5.0), one of the kept hits is kept instead of their sum (`cycles_resample`).
    """
    frame = _frame(n, cycles_basis)
    q = profile.weights.mean(axis=1) / profile.weights.mean(axis=1).sum() if q is None else q
    kernel = cycles_kernel if kernel is None else kernel
    u = rng.random((spp, 4))
    axis = choose_index(PEER_AXIS_PMF, u[:, 0])
    lobe = choose_index(q, u[:, 1])
    r = sample_radii(profile.lobes, lobe, u[:, 2])
    rm = profile.rm[lobe]
    hits, normals, valid = probe_crossings(scene, frame, p, axis, r, 2.0 * np.pi * u[:, 3], np.sqrt(rm**2 - r**2))
    d = np.linalg.norm(hits - p, axis=-1)
    evals = np.stack([kernel(lobe_k, d)[0] for lobe_k in profile.lobes], axis=-1)   # (spp, h, K)
    pdfs = np.stack([kernel(lobe_k, r)[1] for lobe_k in profile.lobes], axis=-1)    # (spp, K)
    e = irradiance(scene, hits.reshape(-1, 3), normals.reshape(-1, 3)).reshape(hits.shape)
    numerator = np.where(valid[..., None], (evals @ profile.weights) * e, 0.0)
    _, cos_a = _radii_and_cosines(frame, p, hits, normals)
    pick = PEER_AXIS_PMF * cos_a
    mis = pick[np.arange(spp), :, axis] / np.maximum(np.sum(pick**2, axis=-1), 1e-300)
    if cut:  # a lobe's probe reaches x only when |x - P| < Rm_k (SPEC §3's p(x))
        lobe_pdf = pdfs[:, None, :] * (d[..., None] < profile.rm)
        density = (lobe_pdf @ q) / np.where(mis > 0, mis, np.inf)
    else:
        density = (pdfs @ q)[:, None] / np.where(mis > 0, mis, np.inf)
    per_hit = _ratio(numerator, density, valid)
    keys = rng.random(valid.shape)
    if resample:
        channel_eval = evals[..., cycles_channel_lobes(profile)]                     # (spp, h, 3), no Color
        chosen, scale = kept_hits(valid, "reservoir-4", keys)
        return cycles_resample(per_hit, _ratio(channel_eval, density, valid).mean(axis=-1), chosen, scale,
                               rng.random(spp))
    return select_hits(per_hit, valid, "reservoir-4", keys)


def cycles_resample(per_hit, sample_weight, chosen, scale, u) -> np.ndarray:
    """Cycles 5.0's resampling (subsurface_disk.h): of the `chosen` hits (spp, h), the first whose running
    sum of ``sample_weight`` (``average(weight)``, the channels' eval / pdf x axis weight) exceeds u
    times their total S, its value times S / its sample weight, times the reservoir's `scale`; none
    where S = 0. Same expectation as the sum of the kept hits, not the same variance."""
    s = np.where(chosen, sample_weight, 0.0)
    total, running = s.sum(axis=1), np.cumsum(s, axis=1)
    pick = np.argmax(u[:, None] * total[:, None] < running, axis=1)
    rows = np.arange(len(u))
    found = (total > 0) & (u * total < running[rows, pick])
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(found, total / s[rows, pick], 0.0) * scale
    return np.where(found[:, None], per_hit[rows, pick] * factor[:, None], 0.0)


# --- Cycles 5.0 --------------------------------------------------------------------------------

def cycles_channel_pmf(profile: Profile) -> np.ndarray:
    """Cycles 5.0's ``bssrdf_sample``: a channel uniformly among those with a radius (all three for a
    `cycles-burley` profile), so lobe k (one per distinct d) with n_k / 3, n_k its channels; its
    ``bssrdf_pdf`` is the same mean over channels. Only for the node's profiles."""
    node = getattr(profile, "cycles", None)
    if node is None:
        raise InputError("--strategy", f"cycles-5.0 models Cycles' Subsurface Scattering node: give a "
                                       f"cycles-burley:color=R:G:B,radius=R:G:B,scale=S profile, not {profile.name!r}")
    d = node.d()
    return np.array([np.count_nonzero(d == lobe.d) for lobe in profile.lobes]) / len(d)


def cycles_channel_lobes(profile: Profile) -> np.ndarray:
    """The lobe of each channel of a `cycles-burley` profile (the one with the channel's d), shape (3,)."""
    d = profile.cycles.d()
    return np.array([next(k for k, lobe in enumerate(profile.lobes) if lobe.d == d_c) for d_c in d])


def cycles_50(scene, profile, p, n, spp, rng):
    """Cycles 5.0 ``subsurface_disk`` (integrator/subsurface_disk.h, closure/bssrdf.h; blender/cycles 97dbe6f).

    Cycles 2.8's disk probe (`cycles_28`: frame, axes, <= 4 hits, the power heuristic on the axis pick
    alone, no ``|x - P| < Rm`` cut, Burley's radial K) with the channel picked uniformly and the pdf the
    mean over channels (`cycles_channel_pmf`), and one of the <= 4 hits resampled by its weight and lit
    alone (`cycles_resample`).
    """
    return cycles_28(scene, profile, p, n, spp, rng, q=cycles_channel_pmf(profile), resample=True)


def area_kernel(lobe, r) -> tuple[np.ndarray, np.ndarray]:
    """`cycles_kernel` with area densities: Burley's R(r) and R(r) / F(Rm), not 2 pi r R(r)."""
    r = np.asarray(r, dtype=np.float64)
    value = np.where(r < lobe.rm, lobe.R(r), 0.0)
    return value, value / CYCLES_BURLEY_TRUNCATE_CDF


def cycles_50_area(scene, profile, p, n, spp, rng):
    """`cycles_50` with one step corrected: eval and pdf as area densities (docs/cycles.md)."""
    return cycles_28(scene, profile, p, n, spp, rng, q=cycles_channel_pmf(profile), kernel=area_kernel, resample=True)


def cycles_50_area_cut(scene, profile, p, n, spp, rng):
    """`cycles_50_area` with the second step corrected: the pdf of a channel whose probe sphere cannot
    hold x (``|x - P| >= Rm_k``) left out, as in SPEC §3's p(x). Unbiased: the axis weight
    ``pick_a |a . n| / sum_b (pick_b |b . n|)^2`` depends on x alone, so it sums to 1 over the axes."""
    return cycles_28(scene, profile, p, n, spp, rng, q=cycles_channel_pmf(profile), kernel=area_kernel, cut=True,
                     resample=True)


# --- appleseed ---------------------------------------------------------------------------------

def appleseed_rmax(profile: Profile) -> float:
    """The Rmax that every lobe shares: sqrt(13.8155 v_max) (gaussianbssrdf.cpp prepare_inputs)."""
    if not all(isinstance(lobe, GaussianLobe) for lobe in profile.lobes):
        raise InputError("--strategy", "appleseed's Gaussian BSSRDF models Gaussian lobes only")
    return math.sqrt(APPLESEED_RMAX2_CONSTANT * max(lobe.v for lobe in profile.lobes))


def appleseed(scene, profile, p, n, spp, rng):
    """appleseed SeparableBSSRDF::do_sample + GaussianBSSRDF (separablebssrdf.cpp bac706e).

    One Rmax for all lobes; lobe by q_k (appleseed picks channels by reflectance);
    r from lobe k truncated at Rmax; one hit chosen uniformly (among the first 16: convex
    objects give at most 2, so the cap never binds here);
    weight f w_a n / P_a with P_b = pi_b |b.n| sum_k q_k G_k(r_b) / 0.999 and the
    power heuristic w_a = P_a^2 / sum_b P_b^2.
    """
    frame = _frame(n, orthonormal_basis)
    rmax = appleseed_rmax(profile)
    q = profile.lobe_pmf
    u = rng.random((spp, 4))
    axis = choose_index(PEER_AXIS_PMF, u[:, 0])
    lobe = choose_index(q, u[:, 1])
    truncated_at_rmax = lambda lobe_k, x: np.sqrt(-2.0 * lobe_k.v * np.log1p(x * math.expm1(-rmax**2 / (2.0 * lobe_k.v))))
    r = np.minimum(sample_radii(profile.lobes, lobe, u[:, 2], truncated_at_rmax), np.nextafter(rmax, 0.0))
    hits, normals, valid = probe_crossings(scene, frame, p, axis, r, 2.0 * np.pi * u[:, 3], np.sqrt(rmax**2 - r**2))
    f = lobe_integrand(scene, profile, p, hits, normals, valid).sum(axis=2)
    r_a, cos_a = _radii_and_cosines(frame, p, hits, normals)
    radial = np.stack([lobe_k.R(r_a) for lobe_k in profile.lobes], axis=-1) @ q / PBRT_RMAX_QUANTILE
    strategy_pdf = PEER_AXIS_PMF * cos_a * np.where(r_a <= rmax, radial, 0.0)        # P_b, (spp, h, 3)
    rows = np.arange(spp)
    chosen = strategy_pdf[rows, :, axis]
    with np.errstate(divide="ignore", invalid="ignore"):
        weight_over_pdf = np.where(chosen > 0, chosen / np.sum(strategy_pdf**2, axis=-1), 0.0)
    per_hit = np.where(valid[..., None], f * weight_over_pdf[..., None], 0.0)
    return select_hits(per_hit, valid, "uniform-one", rng.random(valid.shape))
