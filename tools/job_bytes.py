"""What travels between the client and the workers per task: serialised bytes, measured on a real run.

    .venv/bin/python -m tools.job_bytes smoke [--workers 2]

Runs the suite on a local process pool into a throw-away store and pickles
(protocol 5, as Dask does for these objects) each task's function and
arguments on the way out and its outcome on the way back. A reference image
is counted once, where it is shared (`pool.share`); in a task's arguments it
counts as a Dask key (`KEY_BYTES`), which is what a Dask task carries in its
place. Dask adds its own framing and bookkeeping messages (not counted).
"""

from __future__ import annotations

import argparse
import pickle
import tempfile
from collections import defaultdict
from pathlib import Path

from suites.executors import LocalPool
from suites.runner import run_suite
from suites.store import Store
from suites.suite import load_suite

KEY_BYTES = 40  # a Dask key: '_value-' and a UUID


class _MeasuredPool(LocalPool):
    """A local pool that records the pickled size of every task sent and every result received."""

    def __init__(self, workers):
        super().__init__(workers)
        self.sizes = defaultdict(list)  # (task kind, "to worker" | "from worker" | "shared") -> bytes
        self._shared = []

    def submit(self, fn, *args):
        future = super().submit(fn, *args)
        kind = fn.__name__
        sent = tuple("k" * KEY_BYTES if any(a is s for s in self._shared) else a for a in args)
        self.sizes[kind, "to worker"].append(len(pickle.dumps((fn, sent), protocol=5)))
        future.add_done_callback(lambda f: f.exception() or self.sizes[kind, "from worker"].append(
            len(pickle.dumps(f.result(), protocol=5))))
        return future

    def share(self, value):
        self.sizes["reference data", "shared"].append(len(pickle.dumps(value, protocol=5)))
        self._shared.append(value)
        return value


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    pool = _MeasuredPool(args.workers)
    with tempfile.TemporaryDirectory() as tmp:
        suite = load_suite(args.suite)
        run_suite(suite, Store(Path(tmp) / "s.sqlite"), pool, progress=False)
    print(f"suite {suite.name}: {len(suite.jobs)} jobs")
    for (kind, way), sizes in sorted(pool.sizes.items()):
        print(f"{kind:>17} {way:>11}: {len(sizes):4d} x, mean {sum(sizes) / len(sizes):8.0f} B, "
              f"max {max(sizes):8d} B, total {sum(sizes):10d} B")


if __name__ == "__main__":
    main()
