"""What a strategy plug-in costs on the fast path: the example's correct strategy against the built-in.

`example-disk` (examples/plugin-sampler) computes what the built-in
``mis-uniform/mis/all`` computes (axis MIS, weight MIS, every hit), in plain
numpy behind the hook of impl_numpy/plugin_strategy.py. The ratio of their
CPU times, interleaved in one run, goes to ``extra_info``; no test asserts a time.
"""

from __future__ import annotations

import time

import numpy as np

from bssrdf_api import registry
from bssrdf_api.scene import load_scene
from reference.profile import parse_profile
from reference.strategy import Strategy
from tests.plugins import EXAMPLE, example_site

ROUNDS = 3


def test_strategy_hook_against_the_builtin(benchmark, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    monkeypatch.syspath_prepend(str(example_site(tmp_path)))
    registry._entry_points.cache_clear()
    hook, builtin = registry.implementation("example-disk"), registry.implementation("embree")
    scene, profile, strategy = load_scene("corner").with_resolution((16, 16)), parse_profile("skin"), Strategy()

    def cpu(impl):
        start = time.process_time()
        result = impl.render(scene, profile, strategy, 256, 0, threads=1)
        return time.process_time() - start, result

    cpu(hook), cpu(builtin)  # meshes built and cached for both
    out = benchmark(lambda: cpu(hook)[1])
    ratios = [cpu(hook)[0] / cpu(builtin)[0] for _ in range(ROUNDS)]
    benchmark.extra_info.update(hook_over_builtin_cpu=float(np.median(ratios)), rounds=ROUNDS)
    registry._entry_points.cache_clear()
    assert out.mask.any()
