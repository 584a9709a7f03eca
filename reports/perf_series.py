"""What benchmark sessions say about each timing: the series over sessions that `reports.perf_history` judges.

A session is one pytest-benchmark autosave file. Per benchmark it gives three
series: ``calibrated`` (its median over the session's calibration time: the
geometric mean of the medians of `tests/benchmarks/test_calibration_workload.py`),
``absolute`` (the median, in seconds of the session's clock) and, for a few
pairs, an ``in-run ratio`` the benchmarks measure within one session. Sessions
of another machine folder or another clock are another history.
"""

from __future__ import annotations

import math

import numpy as np

CALIBRATION = "test_calibration_workload.py::"
NOT_TIMINGS = ("test_perf_rates.py::",)  # benchmarks that measure something else (the rates of this rule)
# (name, numerator, denominator) of benchmark medians in one session; both are costs (higher is worse)
MEDIAN_RATIOS = [("weight MIS / single lobe time (skin)", "test_weight_mis_against_single_lobe_on_skin[mis]",
                  "test_weight_mis_against_single_lobe_on_skin[single]")]
# (name, benchmark, extra_info key): the cost is 1 / value (the benchmark stores a speed-up)
INVERSE_EXTRA = [("embreex / Mitsuba LLVM time, same rays (interleaved)", "test_mitsuba_llvm_throughput",
                  "ratio_interleaved")]


def session_label(doc: dict) -> str:
    commit = str((doc.get("commit_info") or {}).get("id") or "")[:10]
    return f"{doc.get('datetime', '?')} {commit}".strip()


def _short(fullname: str) -> str:
    return fullname.split("::", 1)[-1]


def medians(doc: dict) -> dict[str, float]:
    """Each benchmark's median seconds per round, by ``fullname``."""
    return {b["fullname"]: float(b["stats"]["median"]) for b in doc.get("benchmarks", [])
            if b.get("stats") and b["stats"].get("median") and not any(n in b["fullname"] for n in NOT_TIMINGS)}


def calibration_time(doc: dict) -> float | None:
    """Geometric mean of the calibration benchmarks' medians; None unless the session ran both."""
    values = [v for k, v in medians(doc).items() if CALIBRATION in k]
    return float(np.exp(np.mean(np.log(values)))) if len(values) == 2 else None


def calibration_split(doc: dict) -> float | None:
    """The log of the ratio of the session's two calibration medians (Embree batch over numpy kernel):
    how differently that session's machine slowed two kinds of work (None unless it ran both)."""
    values = [v for k, v in sorted(medians(doc).items()) if CALIBRATION in k]
    return float(math.log(values[0] / values[1])) if len(values) == 2 else None


def in_run_ratios(doc: dict) -> dict[str, float]:
    """The cost ratios the benchmarks measure within the session (`MEDIAN_RATIOS`, `INVERSE_EXTRA`)."""
    by_short = {_short(k): v for k, v in medians(doc).items()}
    out = {name: by_short[a] / by_short[b] for name, a, b in MEDIAN_RATIOS if a in by_short and b in by_short}
    for name, bench, key in INVERSE_EXTRA:
        for b in doc.get("benchmarks", []):
            value = (b.get("extra_info") or {}).get(key)
            if _short(b["fullname"]) == bench and isinstance(value, (int, float)) and value > 0:
                out[name] = 1.0 / float(value)
    return out


def session_series(docs: list[dict]) -> list[tuple[str, str, list[float]]]:
    """``(subject, rule, values)`` over the sessions ``docs`` (oldest first), NaN where absent."""
    per: dict[tuple[str, str], dict[int, float]] = {}
    for i, doc in enumerate(docs):
        calib = calibration_time(doc)
        for name, median in medians(doc).items():
            per.setdefault((name, "absolute"), {})[i] = median
            if calib and CALIBRATION not in name:
                per.setdefault((name, "calibrated"), {})[i] = median / calib
        for name, ratio in in_run_ratios(doc).items():
            per.setdefault((name, "in-run ratio"), {})[i] = ratio
    order = {"calibrated": 0, "in-run ratio": 1, "absolute": 2}
    return [(name, rule, [values.get(i, math.nan) for i in range(len(docs))])
            for (name, rule), values in sorted(per.items(), key=lambda kv: (order[kv[0][1]], kv[0][0]))]


def clock(doc: dict) -> str | None:
    """The timer a session was measured with (pytest-benchmark's ``--benchmark-timer``)."""
    return next((b.get("options", {}).get("timer") for b in doc.get("benchmarks", [])), None)


def history_docs(files: list) -> list[dict]:
    """Of `reports.benchmarks.load_benchmark_files`' ``(path, doc)``, oldest first, the sessions of the
    newest one's machine folder and clock: other machines, and CPU against wall seconds, are other series."""
    if not files:
        return []
    newest_path, newest = files[-1]
    return [doc for path, doc in files if path.parent == newest_path.parent and clock(doc) == clock(newest)]
