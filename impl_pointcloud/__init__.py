"""The point-cloud method the talk replaced: Jensen and Buhler, "A Rapid Hierarchical Rendering
Technique for Translucent Materials", SIGGRAPH 2002 (ACM TOG 21(3), 576-581).

Two passes. The pre-pass distributes points evenly over the object's surface at a mean
spacing (`impl_pointcloud.stratify`), each with its position, normal, area and the irradiance
its shadow rays see (`impl_pointcloud.points`). The render pass evaluates SPEC §1's quantity
at each shading point as the sum over the points

    L_c(P) ~ sum_i R_c(|x_i - P|) E_c(x_i) A_i

either exactly over every point within Rm (`impl_pointcloud.exact_sum`, a KD-tree range
query) or hierarchically with the paper's octree and its error criterion ε
(`impl_pointcloud.octree`, `impl_pointcloud.hierarchy`). Parameters: `spacing` (mm) and
`epsilon` (ε = 0: the exact sum), `impl_pointcloud.params`. Deterministic given its point
set: the image's variance is 0 and the method is biased by construction (docs/point-clouds.md).
"""

from impl_pointcloud.params import PARAMS, check_params
from impl_pointcloud.render import estimate_point, render

__all__ = ["PARAMS", "check_params", "estimate_point", "render"]
