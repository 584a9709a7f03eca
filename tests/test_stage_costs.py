"""`tools.stage_costs` on a peer strategy, and the stage `tools.cycles_speed` names when `cycles-5.0` is slower
than `mis-uniform/mis/all` (issue 28: the benchmark names the stage that costs the difference).

Deterministic in what they check: the mutation (a busy wait of 2 ms per call in `cycles-5.0`'s weighing,
about 1000 ns per sample at 2048 samples, against stage differences of tens of ns) must be named.
"""

from __future__ import annotations

import time

from impl_numpy import peer_cycles, peer_cycles50
from reference.strategy import Strategy
from tools.cycles_speed import FAST, MODEL, PROFILE, _costliest
from tools.stage_costs import stage_costs, stage_groups


def _costs(name):
    return stage_groups(stage_costs("plane", PROFILE, Strategy.parse(name), repeats=3, samples=2048))


def test_a_peer_is_timed_in_its_own_stages_and_left_as_it_was():
    before = {name: getattr(peer_cycles50.SHIPPED, name) for name in ("sample_probes", "weigh", "resample")}
    ns = stage_costs("plane", PROFILE, Strategy.parse(MODEL), repeats=2, samples=1024)
    assert all(ns[stage] > 0 for stage in ("sample_probes", "probe_hits", "weigh", "resample", "irradiance"))
    assert "resample" not in vars(peer_cycles50.SHIPPED)  # the wrappers are gone: the class's methods again
    assert {name: getattr(peer_cycles50.SHIPPED, name) for name in before} == before


def test_a_slowed_weighing_is_the_stage_named(monkeypatch):
    right = peer_cycles.weigh

    def slow(*args, **kwargs):
        start = time.thread_time()
        while time.thread_time() - start < 2e-3:
            pass
        return right(*args, **kwargs)

    monkeypatch.setattr(peer_cycles, "weigh", slow)
    assert _costliest(_costs(MODEL), _costs(FAST)) == "weighing"
