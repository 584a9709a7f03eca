"""Samples of volpath along given camera rays: one wavefront per pass (JIT variants) or one call per ray (scalar)."""

from __future__ import annotations

import numpy as np


def trace_jit(mi_scene, origins, direction, k, seed, intersect_only=False):
    """k samples of every pixel as one wavefront: shape (k, P, 3); or the mask (P,)."""
    import drjit as dr
    import mitsuba as mi
    n_pix = origins.shape[0]
    lanes = n_pix * max(k, 1)
    pixel = dr.arange(mi.UInt32, lanes) % n_pix
    o = mi.Point3f(*(dr.gather(mi.Float, mi.Float(origins[:, i]), pixel) for i in range(3)))
    ray = mi.Ray3f(o, mi.Vector3f(*direction.tolist()))
    if intersect_only:
        si = mi_scene.ray_intersect(ray)
        return np.array(si.is_valid() & si.is_medium_transition(), dtype=np.float64)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(dr.opaque(mi.UInt32, seed), lanes)
    radiance, _, _ = mi_scene.integrator().sample(mi_scene, sampler, mi.RayDifferential3f(ray), None, True)
    return np.array(radiance).T.reshape(k, n_pix, 3)


def trace_scalar(mi_scene, origins, direction, k, seed, intersect_only=False):
    """The same with scalar variants: one Python call per ray (slow)."""
    import mitsuba as mi
    d = mi.Vector3f(*direction.tolist())
    if intersect_only:
        out = np.zeros(origins.shape[0])
        for p, o in enumerate(origins):
            si = mi_scene.ray_intersect(mi.Ray3f(mi.Point3f(*o.tolist()), d))
            out[p] = float(si.is_valid() and si.is_medium_transition())
        return out
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, 1)
    integrator = mi_scene.integrator()
    out = np.zeros((k, origins.shape[0], 3))
    for s in range(k):
        for p, o in enumerate(origins):
            ray = mi.RayDifferential3f(mi.Ray3f(mi.Point3f(*o.tolist()), d))
            radiance, _, _ = integrator.sample(mi_scene, sampler, ray, None, True)
            out[s, p] = np.array(radiance)
            sampler.advance()
    return out
