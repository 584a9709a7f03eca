"""Independent parts of a report computed side by side in worker processes.

The report's parts (its sections, the comparison with the baseline) are
CPU-bound and independent: matplotlib drawing, EXR reads, the tests. The
processes are spawned, not forked: a fork copies OpenMP's thread pool in a
state it cannot use (FLIP in a forked child hangs once the parent has run it).
The shared argument reaches each process once, pickled, when it starts.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

_SHARED = None  # (function, shared argument) of this worker process, set by `_receive`


def _receive(fn, shared) -> None:
    global _SHARED
    _SHARED = (fn, shared)


def _call(item):
    fn, shared = _SHARED
    return fn(shared, item)


def map_in_processes(fn, shared, items, processes: int) -> list:
    """``[fn(shared, item) for item in items]``, computed by up to ``processes`` spawned processes.

    ``fn`` is a module-level function; ``shared`` is sent once to each process. Results come back
    pickled, in the order of ``items``, which start in that order (list the longest first). Each
    process runs OpenMP on one thread (``OMP_NUM_THREADS`` is 1 while they start). With
    ``processes`` 1 or a single item, everything runs in this process. An exception in a part is
    raised here.
    """
    items = list(items)
    if processes <= 1 or len(items) <= 1:
        return [fn(shared, item) for item in items]
    omp = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # the processes share the cores: OpenMP (FLIP) one thread each
    try:
        with ProcessPoolExecutor(min(processes, len(items)), mp_context=multiprocessing.get_context("spawn"),
                                 initializer=_receive, initargs=(fn, shared)) as pool:
            return list(pool.map(_call, items))
    finally:
        if omp is None:
            os.environ.pop("OMP_NUM_THREADS")
        else:
            os.environ["OMP_NUM_THREADS"] = omp
