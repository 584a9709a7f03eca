"""Exact values of L_c(P) (SPEC §4): deterministic quadrature, no sampling.

`exact_value(scene, profile, point)` is accurate to <= 1e-9 relative,
`exact_image(scene, profile)` to <= 1e-6 relative per pixel (docs/exact.md).
"""

from reference.exact.value import exact_image, exact_value

__all__ = ["exact_image", "exact_value"]
