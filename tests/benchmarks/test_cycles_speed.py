"""Real Cycles beside the fast path on the Cycles suite's scenes (issue 28 item 5; docs/cycles.md "Speed"):
`tools.cycles_speed.measure` per scene (its docstring lists the figures: marginal time per sample of
real Cycles, ``mis-uniform/mis/all`` and ``cycles-5.0``, TTUV, the two targets' ratios, the stages),
all into ``extra_info``; no test asserts a time. Under ``--benchmark-disable`` (`make test`) the same
code runs on 4 x 4 pixels at a few samples. Without bpy the test skips with the reason.
"""

from __future__ import annotations

import numpy as np
import pytest

from impl_cycles.install import unavailable
from tools.cycles_speed import FAST, MODEL, SUITE, measure


@pytest.mark.parametrize("scene_name", SUITE["scenes"])
def test_cycles_beside_the_fast_path(benchmark, scene_name):
    """Both speed targets of issue 28 item 5 on one scene, as ratios in ``extra_info``."""
    reason = unavailable()
    if reason is not None:
        pytest.skip(f"real Cycles cannot run here: {reason}")
    args = (16, 32, 4, 1, 512, (1, 1)) if benchmark.disabled else ()
    figures = benchmark.pedantic(lambda: measure(scene_name, *args), rounds=1, iterations=1)
    benchmark.extra_info.update(figures)
    assert all(np.isfinite(figures[f"{k}_ttuv_us"]) for k in ("cycles", FAST, MODEL)), figures
