"""The performance judgment's false-alarm rate and power, measured on real benchmark sessions.

Each session is a real pytest-benchmark run (autosaved, in its own process) of a
reduced set: the calibration workload and five fast-path benchmarks. ``nulls``
sessions with no change (every ``load_every``-th with one extra process spinning
on a core for the whole session, beside whatever else loads the machine), then
``slowed`` sessions with the fast path made ``1 + factor`` times slower by the
test-only switch (`slowdown.py`), again some of them loaded.

- false alarm: null session ``i`` judged against the nulls before it (from the
  ``min_history``-th on); *flagged* when any series that may fail the night is
  slower (one session suffices: stricter than the persistence rule), *failed*
  when the persistence rule fails it;
- power: each slowed session judged as the latest after the last ``window``
  nulls (flagged), and each pair of consecutive slowed sessions (failed).

    .venv/bin/python -m tests.benchmarks.perf_rates [--nulls 15] [--slowed 11] [--factor 0.3] [--load-every 3]
                                                    [--storage DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from reports.benchmarks import load_benchmark_files
from reports.perf_history import Rule, failing, judge_sessions
from tests.benchmarks.slowdown import SLOWDOWN_ENV

ROOT = Path(__file__).resolve().parents[2]
SPEED = "tests/benchmarks/test_embree_speed.py::"
SESSION = ["tests/benchmarks/test_calibration_workload.py",
           SPEED + "test_samples_per_second[mis-uniform/mis/all]",
           SPEED + "test_samples_per_second[uniform-disk]",
           SPEED + "test_probe_ray_throughput",
           SPEED + "test_weight_mis_against_single_lobe_on_skin"]
OPTIONS = ["--benchmark-only", "--benchmark-warmup=off", "--benchmark-timer=tests.benchmarks.cpu_time.cpu_seconds",
           "--benchmark-autosave", "-p", "no:cacheprovider", "-q"]


def run_session(storage: Path, factor: float = 0.0, loaded: bool = False, tests=SESSION, rounds: int = 10,
                max_time: float = 0.5):
    """One reduced benchmark session (CPU clock, at least ``rounds`` rounds) saved under ``storage``;
    with ``loaded``, a process spins beside it."""
    env = {**os.environ, SLOWDOWN_ENV: str(factor) if factor else ""}
    load = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if loaded else None
    options = [*OPTIONS, f"--benchmark-min-rounds={rounds}", f"--benchmark-max-time={max_time}",
               f"--benchmark-storage={storage}"]
    try:
        done = subprocess.run([sys.executable, "-m", "pytest", *tests, *options],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    finally:
        if load is not None:
            load.kill()
            load.wait()
    if done.returncode != 0:
        raise RuntimeError(f"benchmark session failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")


def flagged(docs, rule: Rule) -> list[str]:
    """The series of the latest session that are slower (persist = 1) and may fail the night."""
    return [f"{e.subject} ({e.rule})" for e in failing(judge_sessions(docs, replace(rule, persist=1)))]


def rates(null_docs, slow_docs, rule: Rule = Rule()) -> dict:
    """False-alarm and power counts from sessions already run (oldest first)."""
    start = rule.min_history
    null_flags = [flagged(null_docs[:i + 1], rule) for i in range(start, len(null_docs))]
    null_fails = [[e.subject for e in failing(judge_sessions(null_docs[:i + 1], rule))]
                  for i in range(start + rule.persist - 1, len(null_docs))]
    base = null_docs[-rule.window:]
    slow_flags = [flagged(base + [d], rule) for d in slow_docs]
    pairs = [base + [slow_docs[j], slow_docs[j + 1]] for j in range(len(slow_docs) - 1)]
    slow_fails = [[e.subject for e in failing(judge_sessions(docs, rule))] for docs in pairs]
    return {
        "null_comparisons": len(null_flags), "null_flagged": sum(bool(f) for f in null_flags),
        "null_failed_nights": sum(bool(f) for f in null_fails), "null_nights": len(null_fails),
        "slowed_comparisons": len(slow_flags), "slowed_flagged": sum(bool(f) for f in slow_flags),
        "slowed_failed_nights": sum(bool(f) for f in slow_fails), "slowed_nights": len(slow_fails),
        "null_flags": null_flags, "slowed_missed": [i for i, f in enumerate(slow_flags) if not f],
    }


def measure(storage: Path, nulls: int = 15, slowed: int = 11, factor: float = 0.3, load_every: int = 3,
            rule: Rule = Rule()) -> dict:
    """Run the sessions into ``storage`` and return `rates` with the sessions' settings."""
    for i in range(nulls):
        run_session(storage, loaded=i % load_every == load_every - 1)
    for i in range(slowed):
        run_session(storage, factor, loaded=i % load_every == load_every - 1)
    docs = [doc for _, doc in load_benchmark_files(storage)]
    out = rates(docs[:nulls], docs[nulls:], rule)
    out.update(factor=factor, loaded_every=load_every, rule=vars(rule))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nulls", type=int, default=15)
    parser.add_argument("--slowed", type=int, default=11)
    parser.add_argument("--factor", type=float, default=0.3)
    parser.add_argument("--load-every", type=int, default=3, help="every N-th session with a spinning process")
    parser.add_argument("--storage", help="keep the sessions here (default: a temporary folder)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = measure(Path(args.storage or tmp), args.nulls, args.slowed, args.factor, args.load_every)
    print(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
