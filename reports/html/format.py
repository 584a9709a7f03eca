"""How the report writes a number, and how it reads one from a result row."""

from __future__ import annotations

import math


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
