"""Performance judged against the noise between benchmark sessions, never within one.

The rounds of one pytest-benchmark session share that half hour's machine load, so
a test that treats them as independent samples fires on every busy night (issue 18).
Each timing is judged instead as a series over sessions (`reports.perf_series`:
``calibrated``, ``in-run ratio`` and ``absolute``, oldest session first).

The rule (asv-style step detection at the end of the series): the *history* is the
``window`` sessions before the last ``persist``; its median is the level and
``σ = 1.4826 · MAD`` of its log values the spread between sessions. With ``n``
sessions of history, the one-sided ``1 - alpha`` prediction bound for the mean of
``k`` more sessions is ``t(1 - alpha; n - 1) · σ · sqrt(1/k + 1/n)`` (a short
history is trusted less: at alpha = 1%, 8.0σ for one session at n = 3, 3.0σ at n = 10).

- The latest session is *slower* when its log step ``log(value / level)`` exceeds
  ``log(1 + min_effect)`` and the bound for one session: shown, never failed.
- A *performance regression* (fails the night) is a step that persists: each of
  the last ``persist`` sessions steps beyond ``log(1 + min_effect)`` and the bound
  for a mean of ``persist`` sessions (2.2σ at n = 10 for two), so one outlying
  session cannot carry it.

With fewer than ``min_history`` sessions of history the change against the
previous session is reported and nothing fails.

A calibrated series is no steadier than the calibration itself: when the
machine's load slows some kinds of work more than others (a shared host, from
one hour to the next), dividing by the calibration time leaves that difference
in. Its size is measured in every session by the calibration's own two kernels:
if each kind of work drifts by an independent factor of spread σ_w, the log
ratio of the two kernels spreads by √2·σ_w and a benchmark over their geometric
mean by √(3/2)·σ_w. The spread of a calibrated series is therefore taken as at
least √(3/4) times the spread (1.4826·MAD) of that log ratio over the judged
sessions (`split_spread`), which depends on numpy and embreex only, never on
this project's code.

Calibrated and in-run ratios can fail the night; an absolute time only where its
benchmark has no calibrated ratio (the calibration workload missing from the
sessions): on a shared machine an absolute step cannot be told from a busy night.
The calibration workload's own absolute times (the machine's speed) never fail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from reports.benchmarks import load_benchmark_files
from reports.perf_series import CALIBRATION, calibration_split, history_docs, session_label, session_series

FAILING_RULES = ("calibrated", "in-run ratio")


@dataclass(frozen=True)
class Rule:
    """The step rule's parameters (module docstring)."""

    window: int = 10
    persist: int = 2
    min_effect: float = 0.10
    alpha: float = 0.01
    min_history: int = 3

    def bound(self, n: int, k: int = 1) -> float:
        """The prediction bound for the mean of ``k`` sessions, from ``n`` of history, in units of σ."""
        return float(stats.t.ppf(1 - self.alpha, n - 1)) * math.sqrt(1 / k + 1 / n)

    @staticmethod
    def _split_words(entry: "PerfEntry") -> str:
        if entry.least_spread > 0 and entry.spread == entry.least_spread:
            return ", the least a calibrated series gets: the calibration's own two kernels split that much"
        return ""

    def describe(self, entry: "PerfEntry") -> str:
        """The rule's words for one judged series, with its numbers."""
        if entry.verdict == "not in the latest session":
            return "not judged: the latest session did not run it"
        if entry.verdict == "no history":
            return (f"fewer than {self.min_history} sessions before the last {self.persist}: "
                    "the change against the previous session is reported, never failed")
        return (f"each of the last {self.persist} sessions > +{math.expm1(entry.persist_threshold):.1%} above the "
                f"median of the {entry.history} before them (≥ {self.min_effect:.0%} and the {1 - self.alpha:.0%} "
                f"prediction bound for a mean of {self.persist}: {self.bound(entry.history, self.persist):.2f}σ, "
                f"σ = {entry.spread:.1%} between sessions{self._split_words(entry)}); one session is slower beyond "
                f"+{math.expm1(entry.threshold):.1%} ({self.bound(entry.history):.2f}σ)")


@dataclass
class PerfEntry:
    """One series judged by `Rule`: what it is, its values (oldest first) and the verdict."""

    subject: str
    rule: str                   # calibrated | in-run ratio | absolute
    values: list[float]         # one per session, NaN where the session lacks it
    sessions: list[str]
    level: float = math.nan     # median of the history
    spread: float = math.nan    # σ of the history's log values (at least `least_spread`)
    least_spread: float = 0.0   # the calibration's own split (`split_spread`), for a calibrated series
    threshold: float = math.nan  # log step that makes one session slower
    persist_threshold: float = math.nan  # log step each of the last `persist` sessions must pass to fail
    history: int = 0            # sessions in the history
    change: float = math.nan    # latest / level - 1 (/ previous - 1 without history)
    verdict: str = "unchanged"  # regression | slower | faster | unchanged | no history | not in the latest session
    can_fail: bool = True
    text: str = field(default="")

    @property
    def fails(self) -> bool:
        return self.verdict == "regression" and self.can_fail


SPLIT_TO_CALIBRATED = math.sqrt(0.75)  # a calibrated series' spread per spread of the kernels' log ratio


def split_spread(docs: list[dict]) -> float:
    """`SPLIT_TO_CALIBRATED` × 1.4826·MAD of the calibration kernels' log ratio (`calibration_split`) over
    the sessions `docs`: the least spread of a calibrated series (module docstring); 0 with fewer than 3."""
    splits = np.asarray([x for x in map(calibration_split, docs) if x is not None])
    return SPLIT_TO_CALIBRATED * _mad_sigma(splits) if len(splits) >= 3 else 0.0


def _mad_sigma(y: np.ndarray) -> float:
    """1.4826 · MAD: the normal σ of `y`, robust to an outlying session."""
    return 1.4826 * float(np.median(np.abs(y - np.median(y))))


def judge(values: list[float], rule: Rule = Rule(), least_spread: float = 0.0) -> dict:
    """The step rule on one series (oldest first, NaN = absent): level, spread (at least `least_spread`),
    both thresholds, verdict."""
    if not values or not (values[-1] > 0 and math.isfinite(values[-1])):
        return {"verdict": "not in the latest session"}
    y = np.log(np.asarray([v for v in values if v > 0 and math.isfinite(v)], dtype=float))
    recent, history = y[-rule.persist:], y[max(0, len(y) - rule.persist - rule.window):len(y) - rule.persist]
    if len(history) < rule.min_history:
        change = math.expm1(y[-1] - y[-2]) if len(y) >= 2 else math.nan
        return {"verdict": "no history", "change": change, "history": len(history)}
    level = float(np.median(history))
    spread = max(_mad_sigma(history), least_spread)
    floor = math.log1p(rule.min_effect)
    threshold = max(floor, rule.bound(len(history)) * spread)
    persist_threshold = max(floor, rule.bound(len(history), rule.persist) * spread)
    step = recent - level
    persistent = bool(np.all(step > persist_threshold))
    verdict = ("regression" if persistent else "slower" if step[-1] > threshold else
               "faster" if step[-1] < -threshold else "unchanged")
    return {"verdict": verdict, "level": math.exp(level), "spread": spread, "least_spread": least_spread,
            "threshold": threshold, "persist_threshold": persist_threshold, "history": len(history),
            "change": math.expm1(step[-1])}


def judge_sessions(docs: list[dict], rule: Rule = Rule()) -> list[PerfEntry]:
    """Every series of the last ``window + persist`` sessions, judged; oldest session first."""
    docs = docs[-(rule.window + rule.persist):]
    labels = [session_label(d) for d in docs]
    series = session_series(docs)
    calibrated = {name for name, r, _ in series if r == "calibrated"}
    least = split_spread(docs)
    out = []
    for name, kind, values in series:
        entry = PerfEntry(subject=name, rule=kind, values=values, sessions=labels,
                          can_fail=kind in FAILING_RULES or (name not in calibrated and CALIBRATION not in name))
        for key, value in judge(values, rule, least if kind == "calibrated" else 0.0).items():
            setattr(entry, key, value)
        entry.text = rule.describe(entry)
        out.append(entry)
    return out


def failing(entries: list[PerfEntry]) -> list[PerfEntry]:
    """The entries that fail the night: persistent regressions of a rule that may fail."""
    return [e for e in entries if e.fails]


def judge_directory(benchmarks_dir, rule: Rule = Rule()) -> tuple[list[PerfEntry], int]:
    """`judge_sessions` of the autosave files under ``benchmarks_dir`` (`history_docs`); also returns
    how many sessions that history holds."""
    docs = history_docs(load_benchmark_files(benchmarks_dir) if benchmarks_dir else [])
    return judge_sessions(docs, rule), len(docs)
