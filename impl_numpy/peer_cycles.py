"""Cycles 2.8's disk probe: ``subsurface_scatter_disk`` and ``subsurface_scatter_eval``
(intern/cycles/kernel/kernel_subsurface.h, closure/bssrdf.h; docs/peers-sources.md §2),
on the SPEC §1 integrand with Cycles' own kernels.

- frame ``make_orthonormals(Ng)``; closure (our lobe) by its mean weight, the uniform
  rescaled for the radius (``shader_bssrdf_pick``); r from the lobe truncated at its Rm;
- axis from disk_v: N (< 1/2), T (< 3/4, N and T swapped), B (N and B swapped),
  disk_v rescaled for phi; ray ``P + disk_N h + disk_P``, direction ``-disk_N``, length 2h;
- at most 4 hits (reservoir), each weighted by
  ``sum_k w K_k(d) / sum_k q_k K_k(r) * pick_a |a . Ng| / sum_b (pick_b |b . Ng|)^2``
  with r the *sampled* radius: no ``|x - P| < Rm_k`` cut (darker with several lobes),
  and Burley's K radial (brighter off the plane).

The frame, the choices, the segments and the weights are compiled loops over the batch (numba);
the radii come from the fast path's warps (`impl_numpy.warps`). `lobe_kernels` holds the lobes'
``bssrdf_eval`` / ``bssrdf_pdf`` (`reference.peers.cycles_kernel`, or `area_kernel`) as numbers
the loops read.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from impl_numpy.peer_probes import AXIS_CDF, PeerProbes
from impl_numpy.selection import select_hits
from impl_numpy.warps import warp
from reference.lobes import BurleyLobe, CubicLobe, GaussianLobe
from reference.peers import PEER_AXIS_PMF, cycles_kernel

# (disk_N, disk_T, disk_B) after the swap of each axis choice, as rows of (N, T, B).
_ORDER = np.array([[0, 1, 2], [1, 0, 2], [2, 1, 0]])
_BELOW_ONE = np.nextafter(1.0, 0.0)
# the lobe forms of `lobe_kernels`: Burley's radial 2 pi r R(r), and the area densities R(r)
RADIAL_BURLEY, BURLEY, GAUSSIAN, CUBIC = 0, 1, 2, 3


def closure_pmf(profile) -> np.ndarray:
    """q_k proportional to the lobe's mean weight over the channels (``sample_weight``)."""
    mean = profile.weights.mean(axis=1)
    return mean / mean.sum()


@lru_cache(maxsize=32)
def lobe_kernels(profile, kernel=cycles_kernel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per lobe: the form of `kernel`'s eval (radial Burley for `cycles_kernel` on a Burley lobe, else the
    lobe's R), its parameter (d, v or R), Rm, and pdf / eval (read off `kernel` at Rm / 2)."""
    form, param, scale = [], [], []
    for lobe in profile.lobes:
        if isinstance(lobe, BurleyLobe):
            form.append(RADIAL_BURLEY if kernel is cycles_kernel else BURLEY)
            param.append(lobe.d)
        elif isinstance(lobe, GaussianLobe):
            form.append(GAUSSIAN)
            param.append(lobe.v)
        elif isinstance(lobe, CubicLobe):
            form.append(CUBIC)
            param.append(lobe.R_max)
        else:
            raise ValueError(f"Cycles' kernels: no compiled form for {type(lobe).__name__}")
        value, pdf = kernel(lobe, 0.5 * lobe.rm)
        scale.append(float(pdf / value))
    return np.array(form), np.array(param), np.asarray(profile.rm, dtype=np.float64), np.array(scale)


@njit(cache=True, nogil=True, inline="always")
def _eval(form, p, rm, r):
    """One lobe's ``bssrdf_eval`` at r (0 from Rm on)."""
    if not r < rm:
        return 0.0
    if form == RADIAL_BURLEY:  # e^{-r/d} = (e^{-r/3d})^3: one exp
        t = math.exp(-r / (3.0 * p))
        return (t * t * t + t) / (4.0 * p)
    if form == BURLEY:
        x = max(r, 1e-200 * p)
        t = math.exp(-x / (3.0 * p))
        return (t * t * t + t) / (8.0 * math.pi * p * x)
    if form == GAUSSIAN:
        return math.exp(-r * r / (2.0 * p)) / (2.0 * math.pi * p)
    w = p - r
    return 10.0 * w * w * w / (math.pi * p ** 5)


@njit(cache=True, nogil=True)
def eval_kernels(form, param, rm, scale, r):
    """`_eval` and pdf of every lobe at every radius: shapes (n, K), (n, K) (the tests' view of the loops)."""
    n, k = len(r), len(form)
    value, pdf = np.empty((n, k)), np.empty((n, k))
    for i in range(n):
        for j in range(k):
            value[i, j] = _eval(form[j], param[j], rm[j], r[i])
            pdf[i, j] = value[i, j] * scale[j]
    return value, pdf


@njit(cache=True, nogil=True, inline="always")
def _choose_rescaled(cdf, u):
    """The index i with cdf[i-1] <= u < cdf[i] (at most len - 1) and the uniform left over."""
    i = 0
    while i < len(cdf) - 1 and cdf[i] <= u:
        i += 1
    lo = cdf[i - 1] if i > 0 else 0.0
    rest = (u - lo) / (cdf[i] - lo) if cdf[i] > lo else 0.0
    return i, min(max(rest, 0.0), _BELOW_ONE)


@njit(cache=True, nogil=True)
def _choices(u, lobe_cdf, axis_cdf):
    """Lobe and disk_u from u[0], axis and disk_v from u[1], per sample (``shader_bssrdf_pick``)."""
    n = u.shape[1]
    lobe, axis = np.empty(n, np.int64), np.empty(n, np.int64)
    disk_u, disk_v = np.empty(n), np.empty(n)
    for i in range(n):
        lobe[i], disk_u[i] = _choose_rescaled(lobe_cdf, u[0, i])
        axis[i], disk_v[i] = _choose_rescaled(axis_cdf, u[1, i])
    return lobe, disk_u, axis, disk_v


@njit(cache=True, nogil=True)
def _segments(P, N, lobe, r, axis, disk_v, rm, order):
    """Frames ``make_orthonormals(N)`` (util_math.h: T = normalize((1, 1, 1) x N), or (-1, 1, 1) x N when
    N's components are all equal; B = N x T) and the probe segments ``P + disk_N h + disk_P``,
    direction ``-disk_N``, length 2h, h = sqrt(Rm^2 - r^2)."""
    n = len(P)
    frames, start, direction, length = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    for i in range(n):
        x, y, z = N[i, 0], N[i, 1], N[i, 2]
        generic = x != y or x != z
        t0, t1, t2 = z - y, (x - z) if generic else (x + z), (y - x) if generic else (-y - x)
        norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 / norm, t1 / norm, t2 / norm
        frames[i, 0, 0], frames[i, 0, 1], frames[i, 0, 2] = x, y, z
        frames[i, 1, 0], frames[i, 1, 1], frames[i, 1, 2] = t0, t1, t2
        frames[i, 2, 0], frames[i, 2, 1], frames[i, 2, 2] = y * t2 - z * t1, z * t0 - x * t2, x * t1 - y * t0
        a, b, c = order[axis[i], 0], order[axis[i], 1], order[axis[i], 2]
        phi = 2.0 * math.pi * disk_v[i]
        cu, su = r[i] * math.cos(phi), r[i] * math.sin(phi)
        h = math.sqrt(max(rm[lobe[i]] ** 2 - r[i] * r[i], 0.0))
        for j in range(3):
            start[i, j] = P[i, j] + h * frames[i, a, j] + (cu * frames[i, b, j] + su * frames[i, c, j])
            direction[i, j] = -frames[i, a, j]
        length[i] = 2.0 * h
    return frames, start, direction, length


def sample_probes(profile, P, frames, rng, pmf=None) -> PeerProbes:
    """The probe segments; `pmf` the lobe choice (default Cycles 2.8's `closure_pmf`)."""
    u = rng.random((2, len(P)))  # u_closure, disk_v
    lobe_cdf = np.cumsum(closure_pmf(profile) if pmf is None else pmf)
    lobe, disk_u, axis, disk_v = _choices(u, lobe_cdf, AXIS_CDF)
    r = np.empty(len(P))
    for k, lobe_k in enumerate(profile.lobes):
        rows = np.nonzero(lobe == k)[0] if len(profile.lobes) > 1 else slice(None)
        r[rows] = warp(lobe_k, disk_u[rows])
    P, N = np.ascontiguousarray(P, dtype=np.float64), np.ascontiguousarray(frames[:, 0], dtype=np.float64)
    frames, start, direction, length = _segments(P, N, lobe, r, axis, disk_v, np.asarray(profile.rm, np.float64), _ORDER)
    return PeerProbes(frames, axis, r, start, direction, length, np.ones(len(P), dtype=bool))


@njit(cache=True, nogil=True)
def _most_hits(ray):
    """The largest number of hits of one segment (`ray` sorted)."""
    most = run = 0
    for i in range(len(ray)):
        run = run + 1 if i > 0 and ray[i] == ray[i - 1] else 1
        most = max(most, run)
    return most


def select(probes, ray, normal, n, rng):
    """Cycles' <= 4 hits (``subsurface_disk``'s reservoir); where no segment has more, all of them, weight 1,
    without drawing the reservoir's keys (the same choice: an order among kept hits changes nothing)."""
    if _most_hits(ray) <= 4:
        return np.arange(len(ray)), np.ones(len(ray))
    return select_hits(ray, n, "reservoir-4", rng)


@njit(cache=True, nogil=True, error_model="numpy")
def _weigh(ray, offset, normal, frames, axis, r, form, param, rm, scale, weights, q, cut, pick_pmf):
    """Per hit: eval ``sum_k w[k] K_k(d)`` (h, 3), ``d = sqrt(r^2 + ((x - P) . a)^2)`` for the probe's axis a, and density ``sum_k q_k pdf_k(r) x sum_b pick_b^2 /
    pick_a``, ``pick_b = pick_pmf[b] |b . Ng|`` (inf where the chosen axis grazes)."""
    h, K = len(ray), len(form)
    evals, density = np.zeros((h, 3)), np.empty(h)
    for i in range(h):
        s = ray[i]
        # |x - P| from the probe: its disk point lies r from P across the axis (exact), and only the
        # part along the axis comes from Embree's float32 hit (which can fall on P when r is tiny)
        along = (frames[s, axis[s], 0] * offset[i, 0] + frames[s, axis[s], 1] * offset[i, 1]
                 + frames[s, axis[s], 2] * offset[i, 2])
        d = math.sqrt(r[s] * r[s] + along * along)
        pdf = 0.0
        for k in range(K):
            e = _eval(form[k], param[k], rm[k], d)
            for c in range(3):
                evals[i, c] += e * weights[k, c]
            if not cut or d < rm[k]:
                pdf += q[k] * _eval(form[k], param[k], rm[k], r[s]) * scale[k]
        squares, chosen = 0.0, 0.0
        for b in range(3):
            pick = pick_pmf[b] * abs(frames[s, b, 0] * normal[i, 0] + frames[s, b, 1] * normal[i, 1]
                                     + frames[s, b, 2] * normal[i, 2])
            squares += pick * pick
            if b == axis[s]:
                chosen = pick
        density[i] = pdf * squares / chosen
    return evals, density


def weigh(profile, probes, ray, offset, normal, pmf=None, kernel=cycles_kernel, cut=False):
    """Cycles' eval (h, 3) and the density it divides by, pdf / axis weight (h,); `pmf` and `kernel`
    (eval, pdf of one lobe) default to Cycles 2.8's; `cut` leaves out the pdf of a lobe whose Rm the
    hit lies beyond (cycles-5.0-area-cut)."""
    q = closure_pmf(profile) if pmf is None else pmf
    weights = np.ascontiguousarray(profile.weights, dtype=np.float64)
    return _weigh(np.ascontiguousarray(ray, dtype=np.int64), np.ascontiguousarray(offset, dtype=np.float64),
                  np.ascontiguousarray(normal, dtype=np.float64), probes.frames, probes.axis_index, probes.r,
                  *lobe_kernels(profile, kernel), weights, np.asarray(q, dtype=np.float64), cut, PEER_AXIS_PMF)
