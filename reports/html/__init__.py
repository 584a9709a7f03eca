"""The report page's sections, each a function from data to an HTML string.

Every string that comes from a file, the store or git goes through `esc`.
"""

from __future__ import annotations

import math
from html import escape


def esc(value) -> str:
    """HTML-escape any value's text (quotes included, so it is safe in attributes too)."""
    return escape("" if value is None else str(value), quote=True)


def fmt(value, digits: int = 3) -> str:
    """A number in ``digits`` significant digits; '—' for missing or NaN."""
    if value is None:
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return esc(value)
    if math.isnan(v):
        return "—"
    return f"{v:.{digits}g}"


def table(headers: list[str], rows: list[list[str]], cls: str = "") -> str:
    """A table from already-escaped cell HTML; ``headers`` are plain text."""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(c if c.startswith("<td") else f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{esc(cls)}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def section(anchor: str, title: str, body: str) -> str:
    """A titled page section with an anchor for the navigation bar."""
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>{body}</section>'


def missing(what: str) -> str:
    """The line a section shows when its data is not in this run."""
    return f'<p class="missing">{esc(what)}</p>'
