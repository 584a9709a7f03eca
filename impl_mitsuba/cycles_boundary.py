"""Cycles' random-walk boundary as a Mitsuba 3 BSDF (``boundary=cycles:IOR:ROUGHNESS``, docs/cycles.md).

What blender/cycles 5.0 does where its walk meets the surface (``integrator/subsurface.h``):

- **entry** (``subsurface_entry_bounce``, method RANDOM_WALK): a microfacet normal ``H`` drawn from
  GGX's distribution of visible normals with ``alpha`` = the node's Roughness, the camera ray
  refracted through it with ``eta = 1 / IOR``, ``wo = -eta wi + (eta (H.wi) - sqrt(1 - eta^2 (1 -
  (H.wi)^2))) H``; the direction only: the throughput keeps weight 1 (no Fresnel, no shadowing
  term); a direction that does not point inside is a lost sample;
- **exit**: the walk ends where it first meets the surface, which then carries a white diffuse BSDF
  (``subsurface_shader_data_setup``): the light leaves by a Lambertian lobe of weight 1, and no
  light is reflected back into the medium.

So seen from outside the boundary only transmits (a glossy refraction), seen from inside it is a
diffuse transmitter: ``f(wi, wo) = 1/pi`` for ``wi`` inside and ``wo`` outside, 0 otherwise. Volpath
connects to a directional light from the exit point through it, as Cycles' exit point does.
Mitsuba's ``MicrofacetDistribution`` (GGX, visible normals) is the same distribution as Cycles'
``microfacet_ggx_sample_vndf``; a roughness below `MIN_ALPHA` is a smooth interface.
"""

from __future__ import annotations

import functools
import math

PLUGIN = "cycles_walk_boundary"
MIN_ALPHA = 1e-4


@functools.cache
def register(variant: str) -> str:
    """Register the BSDF `PLUGIN` for the active Mitsuba `variant` (once per variant); returns its name."""
    import drjit as dr
    import mitsuba as mi

    class CyclesWalkBoundary(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.eta = 1.0 / float(props.get("ior", 1.4))
            self.distribution = mi.MicrofacetDistribution(mi.MicrofacetType.GGX,
                                                          max(float(props.get("alpha", 1.0)), MIN_ALPHA), True)
            entry = mi.BSDFFlags.GlossyTransmission | mi.BSDFFlags.FrontSide
            exit_ = mi.BSDFFlags.DiffuseTransmission | mi.BSDFFlags.BackSide
            self.m_components = [entry, exit_]
            self.m_flags = entry | exit_

        def sample(self, ctx, si, sample1, sample2, active):
            cos_i = mi.Frame3f.cos_theta(si.wi)
            outside = cos_i > 0
            h, _ = self.distribution.sample(si.wi, sample2)          # entry: GGX visible normal
            cos_hi = dr.dot(h, si.wi)
            root = dr.maximum(dr.sqrt(dr.maximum(1.0 - self.eta**2 * (1.0 - cos_hi**2), 0.0)), 1e-7)
            refracted = -self.eta * si.wi + (self.eta * cos_hi - root) * h
            lambert = mi.warp.square_to_cosine_hemisphere(sample2)   # exit: Lambertian, outwards
            bs = mi.BSDFSample3f()
            bs.wo = dr.select(outside, refracted, lambert)
            bs.pdf = dr.select(outside, 1.0, mi.warp.square_to_cosine_hemisphere_pdf(lambert))
            bs.eta = 1.0
            bs.sampled_component = dr.select(outside, mi.UInt32(0), mi.UInt32(1))
            bs.sampled_type = dr.select(outside, mi.UInt32(int(mi.BSDFFlags.GlossyTransmission)),
                                        mi.UInt32(int(mi.BSDFFlags.DiffuseTransmission)))
            valid = active & dr.select(outside, mi.Frame3f.cos_theta(refracted) < 0, cos_i < 0)
            return bs, dr.select(valid, mi.Color3f(1.0), mi.Color3f(0.0))

        def eval(self, ctx, si, wo, active):
            return dr.select(self._exits(si, wo), mi.Color3f(mi.Frame3f.cos_theta(wo) / math.pi), mi.Color3f(0.0))

        def pdf(self, ctx, si, wo, active):
            return dr.select(self._exits(si, wo), mi.Frame3f.cos_theta(wo) / math.pi, 0.0)

        def eval_pdf(self, ctx, si, wo, active):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def _exits(self, si, wo):
            return (mi.Frame3f.cos_theta(si.wi) < 0) & (mi.Frame3f.cos_theta(wo) > 0)

        def to_string(self):
            return f"CyclesWalkBoundary[eta={self.eta}]"

    mi.register_bsdf(PLUGIN, lambda props: CyclesWalkBoundary(props))
    return PLUGIN
