"""Disk probes with axis MIS and weight MIS, written as a renderer would (King et al. 2013).

Two strategies share the sampling and differ in one line of the density:

- ``CORRECT``: p(x) = sum_a pi_a |a . n| sum_k q_k pdf_disk_k(r_a) 1[|x - P| < Rm_k]
  (SPEC §3): a probe of lobe k lies inside the sphere of radius Rm_k about P,
  so lobe k cannot find a point farther than Rm_k;
- ``NO_CUT``: the same sum without 1[|x - P| < Rm_k], as Cycles ships it: the
  density is too large wherever a far point is close to another axis's line,
  which darkens multi-lobe profiles (about 1% on skin) off flat regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Probes:
    start: np.ndarray      # (n, 3)
    direction: np.ndarray  # (n, 3) unit
    length: np.ndarray     # (n,)
    frames: np.ndarray     # (n, 3, 3) rows N, T, B of each sample's shading frame


def _choose(pmf, u):
    return np.minimum(np.searchsorted(np.cumsum(pmf), u, side="right"), len(pmf) - 1)


class DiskMIS:
    """Axis from the job's strategy (``strategy.axis_pmf``), lobe by ``profile.lobe_pmf``, every hit."""

    def __init__(self, rm_cut: bool):
        self.rm_cut = rm_cut

    def sample_probes(self, profile, strategy, P, frames, rng):
        n = len(P)
        u = rng.random((n, 4))
        axis = _choose(strategy.axis_pmf, u[:, 0])
        lobe = _choose(profile.lobe_pmf, u[:, 1])
        r = np.empty(n)
        for k, lobe_k in enumerate(profile.lobes):
            r[lobe == k] = lobe_k.warp(u[lobe == k, 2])
        rows = np.arange(n)
        a = frames[rows, axis]                       # probe axis
        s, t = frames[rows, (axis + 1) % 3], frames[rows, (axis + 2) % 3]  # disk plane
        phi = 2 * np.pi * u[:, 3]
        disk = P + r[:, None] * (np.cos(phi)[:, None] * s + np.sin(phi)[:, None] * t)
        h = np.sqrt(np.maximum(profile.rm[lobe] ** 2 - r * r, 0.0))
        return Probes(disk - h[:, None] * a, a, 2 * h, frames)

    def weigh(self, profile, strategy, probes, ray, offset, normal):
        frames = probes.frames[ray]                          # (h, 3, 3)
        along = np.einsum("hij,hj->hi", frames, offset)      # offset along N, T, B
        d = np.linalg.norm(offset, axis=1)
        r_axis = np.sqrt(np.maximum(d[:, None] ** 2 - along ** 2, 0.0))  # distance from each axis line
        cos = np.abs(np.einsum("hij,hj->hi", frames, normal))
        p = np.zeros(len(d))
        for k, lobe in enumerate(profile.lobes):
            term = (strategy.axis_pmf * cos * lobe.pdf_disk(r_axis)).sum(axis=1)
            cut = d < lobe.rm if self.rm_cut else 1.0
            p += profile.lobe_pmf[k] * term * cut
        return profile.Rd(d), p


CORRECT = DiskMIS(rm_cut=True)
NO_CUT = DiskMIS(rm_cut=False)
