"""A CPU-time clock for pytest-benchmark: ``--benchmark-timer=tests.benchmarks.cpu_time.cpu_seconds``.

The CPU seconds of this process (all its threads) and of its children that have
ended (a subprocess, a process pool shut down). Other processes' load leaves it
nearly untouched, where it multiplies wall time: on this 2-core machine shared by
eight sessions (load average ~10), wall-time medians of the same code varied 3–8×
between sessions (docs/report.md).
"""

from __future__ import annotations

import resource
import time


def cpu_seconds() -> float:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime
