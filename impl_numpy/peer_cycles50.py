"""Cycles 5.0's disk probe on Embree (integrator/subsurface_disk.h, closure/bssrdf.h; docs/cycles.md):
Cycles 2.8's (`impl_numpy.peer_cycles`) with the channel picked uniformly and the pdf the mean over
channels (`reference.peers.cycles_channel_pmf`), for the Subsurface Scattering node's profiles, and one
of the <= 4 hits resampled by its weight (``average`` over the channels of eval / pdf x axis weight,
without the Color) and lit alone, its value times the weights' sum over its own
(`reference.peers.cycles_resample`).
`AREA`: the same with Burley's eval and pdf as area densities (`reference.peers.area_kernel`);
`AREA_CUT`: besides, a channel's pdf left out where the hit lies beyond its Rm (unbiased).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from impl_numpy import peer_cycles
from reference.peers import area_kernel, cycles_channel_lobes, cycles_channel_pmf, cycles_kernel


@lru_cache(maxsize=32)
def channel_lobes(profile) -> tuple[np.ndarray, np.ndarray]:
    """Each channel's lobe and 1 / its weight w[k(c), c] (0 for a channel of Color 0), remembered per profile."""
    lobes = cycles_channel_lobes(profile)
    w = profile.weights[lobes, np.arange(3)]
    with np.errstate(divide="ignore"):
        return lobes, np.where(w > 0, 1.0 / w, 0.0)


@njit(cache=True, nogil=True, error_model="numpy")
def _resample(ray, offset, f, p, weight, lobes, inverse_w, form, param, rm, u):
    """Per sample (its hits consecutive in `ray`), the hit whose running sum of sample weights first
    exceeds u S, S their total, and its factor S / its sample weight; none where S = 0. A channel's
    eval is f_c / w[k(c), c] (f_c = w[k(c), c] eval_k(c)), or eval_k(c) itself where Color_c = 0."""
    h = len(ray)
    chosen, factor, s = np.empty(h, np.int64), np.empty(h), np.zeros(h)
    m = start = 0
    while start < h:
        end = start + 1
        while end < h and ray[end] == ray[start]:
            end += 1
        total = 0.0
        for i in range(start, end):
            if p[i] > 0 and np.isfinite(p[i]):  # Cycles: eval / pdf, 0 where the pdf is 0
                e = 0.0
                for c in range(3):
                    if inverse_w[c] > 0:
                        e += f[i, c] * inverse_w[c]
                    else:
                        k = lobes[c]
                        d = math.sqrt(offset[i, 0] ** 2 + offset[i, 1] ** 2 + offset[i, 2] ** 2)
                        e += peer_cycles._eval(form[k], param[k], rm[k], d)
                s[i] = e / 3.0 * weight[i] / p[i]
            total += s[i]
        target, running = u[ray[start]] * total, 0.0
        for i in range(start, end):
            running += s[i]
            if total > 0 and target < running:
                chosen[m], factor[m] = i, total / s[i]
                m += 1
                break
        start = end
    return chosen[:m], factor[:m]


class CyclesDisk:
    """A peer module (impl_numpy/peers.py) for Cycles 5.0, with `kernel` its lobe densities."""

    def __init__(self, kernel, cut=False):
        self.kernel, self.cut = kernel, cut

    def sample_probes(self, profile, P, frames, rng):
        return peer_cycles.sample_probes(profile, P, frames, rng, pmf=cycles_channel_pmf(profile))

    def select(self, probes, ray, normal, n, rng):
        return peer_cycles.select(probes, ray, normal, n, rng)

    def weigh(self, profile, probes, ray, offset, normal):
        return peer_cycles.weigh(profile, probes, ray, offset, normal, pmf=cycles_channel_pmf(profile),
                                 kernel=self.kernel, cut=self.cut)

    def resample(self, profile, ray, offset, f, p, weight, n, rng):
        """The kept hit of each sample and its factor S / s (one uniform per sample)."""
        form, param, rm, _ = peer_cycles.lobe_kernels(profile, self.kernel)
        return _resample(ray, offset, f, p, weight, *channel_lobes(profile), form, param, rm, rng.random(n))


SHIPPED = CyclesDisk(cycles_kernel)
AREA = CyclesDisk(area_kernel)
AREA_CUT = CyclesDisk(area_kernel, cut=True)
