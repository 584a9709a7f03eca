"""How the report writes a number, and how it reads one from a result row."""

from __future__ import annotations

import math

from metrics.verdict import job_verdict

VERDICT_CLASS = {"broken": "bad", "biased": "bad", "unbiased": "good", "not testable": "dim", "failed": "bad"}


def fmt(value, digits: int = 3) -> str:
    """A number in ``digits`` significant digits; '—' for missing or NaN; any other value as its text."""
    if value is None:
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "—"
    return f"{v:.{digits}g}"


def value(row, name) -> float:
    """A metric of a result row as a float; NaN when absent."""
    try:
        return float(row.get(name))
    except (TypeError, ValueError):
        return math.nan


def is_best(v: float, best: float | None) -> bool:
    """True when ``v`` is finite and equals the column's best ``best``."""
    return best is not None and math.isfinite(v) and v == best


def verdict_cell(row) -> dict:
    """The bias verdict of a result row as a cell ``{text, cls, title}`` (`metrics.verdict.job_verdict`):
    a not-testable job's tooltip says what would make it testable."""
    v = job_verdict(row)
    if v.kind == "unbiased":
        mdb = value(row, "bias_mdb_run")
        return {"text": f"no (MDB {mdb:.2%})" if math.isfinite(mdb) else "no", "cls": "good",
                "title": f"no bias detected by the run-level verdict, which detects a relative bias of {mdb:.2%} "
                         "with 80% power" if math.isfinite(mdb) else None}
    return {"text": v.text, "cls": VERDICT_CLASS[v.kind], "title": f"testable with {v.remedy}" if v.remedy else None}
