"""Cycles 5.0's disk probe on Embree (integrator/subsurface_disk.h, closure/bssrdf.h; docs/cycles.md):
Cycles 2.8's (`impl_numpy.peer_cycles`) with the channel picked uniformly and the pdf the mean over
channels (`reference.peers.cycles_channel_pmf`), for the Subsurface Scattering node's profiles.
`AREA`: the same with Burley's eval and pdf as area densities (`reference.peers.area_kernel`);
`AREA_CUT`: besides, a channel's pdf left out where the hit lies beyond its Rm (unbiased). Cycles resamples one of its <= 4 hits by weight; the
sum of the reservoir's weights kept here has the same expectation.
"""

from __future__ import annotations

from impl_numpy import peer_cycles
from reference.peers import area_kernel, cycles_channel_pmf, cycles_kernel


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


SHIPPED = CyclesDisk(cycles_kernel)
AREA = CyclesDisk(area_kernel)
AREA_CUT = CyclesDisk(area_kernel, cut=True)
