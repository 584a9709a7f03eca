"""Run the real `bssrdf-bench` command line in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys


def bench(*args: str, cwd=None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bssrdf_bench", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def bench_json(*args: str, **kwargs) -> dict:
    done = bench(*args, "--json", **kwargs)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)
