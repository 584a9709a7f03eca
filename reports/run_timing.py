"""What a run cost: wall time per suite group, from the outcomes the store already holds.

Each job row has ``seconds`` (its own time) and ``finished_at``; a job started at
``finished_at - seconds``. A group's wall time is the span from its first job's
start to its last job's end (its jobs run side by side on the pool), its job time
the sum of its jobs' seconds. Groups are the suite file's ``[[groups]]`` (a job in
two groups counts in the first, as the suite runs it once); a suite that cannot
be loaded any more puts every job in one group.
"""

from __future__ import annotations

import math
import tomllib
from datetime import datetime
from importlib import resources

import pandas as pd

from bssrdf_api.errors import InputError
from suites.suite import BUILTIN_SUITES, parse_suite

ALL = "all jobs"


def _seconds_between(start, end) -> float:
    try:
        return (datetime.fromisoformat(str(end)) - datetime.fromisoformat(str(start))).total_seconds()
    except (TypeError, ValueError):
        return math.nan


def suite_groups(suite: str) -> dict[str, str]:
    """``{job_key: group name}`` of a built-in suite; {} for any other (or one that no longer parses)."""
    if suite not in BUILTIN_SUITES:
        return {}
    data = tomllib.loads(resources.files("suites").joinpath(f"{suite}.toml").read_text())
    base = resources.files("suites")
    out: dict[str, str] = {}
    for i, group in enumerate(data.get("groups", [])):
        one = {k: v for k, v in data.items() if k != "groups"} | {"groups": [group]}
        try:
            jobs = parse_suite(one, source=suite, base=base).jobs
        except InputError:
            return {}
        for job in jobs:
            out.setdefault(job.key, str(group.get("name", f"groups[{i}]")))
    return out


def group_times(results: pd.DataFrame, groups: dict[str, str]) -> dict[str, dict]:
    """Per group: ``jobs``, ``wall_s`` (first start to last end) and ``job_s`` (sum of job seconds)."""
    out = {}
    frame = results.assign(group=results["job_key"].map(lambda k: groups.get(k, ALL)))
    for name, jobs in frame.groupby("group", sort=False):
        seconds = pd.to_numeric(jobs["seconds"], errors="coerce").fillna(0.0)
        ends = pd.to_datetime(jobs["finished_at"], errors="coerce", utc=True, format="ISO8601")
        starts = ends - pd.to_timedelta(seconds, unit="s")
        wall = (ends.max() - starts.min()).total_seconds() if ends.notna().any() else math.nan
        out[str(name)] = {"jobs": int(len(jobs)), "wall_s": float(wall), "job_s": float(seconds.sum())}
    return out


def run_times(run: dict, results: pd.DataFrame, groups: dict[str, str]) -> dict:
    """The run's wall time (``started_at`` to ``ended_at``) and its `group_times`."""
    return {"wall_s": _seconds_between(run.get("started_at"), run.get("ended_at")),
            "groups": group_times(results, groups)}
