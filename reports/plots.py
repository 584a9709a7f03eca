"""Plots as inline SVG, written by hand (no plotting library): log-log curves, bars, trends.

Every mark carries a ``<title>`` with its numbers, so a value can be read off
the page by hovering, and every label is HTML-escaped.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np

# Tableau 10: distinct on white and in print
PALETTE = ["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
           "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"]
_FONT = 'font-family="system-ui, sans-serif" font-size="11"'


def colour(i: int) -> str:
    """The ``i``-th colour of the palette (cycling)."""
    return PALETTE[i % len(PALETTE)]


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def _log_range(values) -> tuple[float, float]:
    v = np.asarray([x for x in values if x > 0 and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = math.floor(math.log10(v.min())), math.ceil(math.log10(v.max()))
    return float(lo), float(hi if hi > lo else lo + 1)


def _decade_label(e: int) -> str:
    return f"1e{e}" if not -2 <= e <= 3 else _fmt(10.0 ** e)


def _log_y_frame(width, height, left, top, pw, ph, y0, y1):
    """The opening of a plot with a log y axis from 10^y0 to 10^y1: its SVG parts and the y mapping."""
    def py(y):
        return top + ph - (math.log10(y) - y0) / (y1 - y0) * ph

    out = [f'<svg class="plot" viewBox="0 0 {width} {height}" width="{width}" height="{height}" {_FONT}>',
           f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="#fff" stroke="#999"/>']
    for e in range(int(y0), int(y1) + 1):
        y = py(10.0 ** e)
        out.append(f'<line x1="{left}" y1="{y:.1f}" x2="{left + pw}" y2="{y:.1f}" stroke="#e4e4e4"/>'
                   f'<text x="{left - 4}" y="{y + 4:.1f}" text-anchor="end">{_decade_label(e)}</text>')
    return out, py


def loglog_svg(series: list[dict], xlabel: str, ylabel: str, width: int = 440, height: int = 300) -> str:
    """Curves ``y(x)`` on log-log axes with decade grid lines.

    Parameters
    ----------
    series : list of dict
        Each ``{"label", "x", "y", "colour"}``; points with non-positive values are dropped.
    xlabel, ylabel : str
        Axis titles.
    """
    left, right, top, bottom = 56, 12, 10, 40
    pw, ph = width - left - right, height - top - bottom
    xs = [x for s in series for x in s["x"]]
    ys = [y for s in series for y in s["y"]]
    x0, x1 = _log_range(xs)
    y0, y1 = _log_range(ys)

    def px(x):
        return left + (math.log10(x) - x0) / (x1 - x0) * pw

    out, py = _log_y_frame(width, height, left, top, pw, ph, y0, y1)
    for e in range(int(x0), int(x1) + 1):
        x = px(10.0 ** e)
        out.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{top + ph}" stroke="#e4e4e4"/>'
                   f'<text x="{x:.1f}" y="{top + ph + 14}" text-anchor="middle">{_decade_label(e)}</text>')
    out.append(f'<text x="{left + pw / 2}" y="{height - 6}" text-anchor="middle">{escape(xlabel)}</text>'
               f'<text transform="translate(12 {top + ph / 2}) rotate(-90)" text-anchor="middle">{escape(ylabel)}</text>')
    for s in series:
        pts = [(x, y) for x, y in zip(s["x"], s["y"]) if x > 0 and y > 0 and math.isfinite(x) and math.isfinite(y)]
        if not pts:
            continue
        path = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in pts)
        label = escape(s["label"])
        out.append(f'<g class="series"><title>{label}</title>'
                   f'<polyline points="{path}" fill="none" stroke="{s["colour"]}" stroke-width="1.8"/>')
        for (x, y), extra in zip(pts, s.get("notes", [""] * len(pts))):
            out.append(f'<circle cx="{px(x):.1f}" cy="{py(y):.1f}" r="2.6" fill="{s["colour"]}">'
                       f'<title>{label}: {escape(xlabel)} {_fmt(x)}, {escape(ylabel)} {_fmt(y)}{escape(extra)}</title></circle>')
        out.append("</g>")
    out.append("</svg>")
    return "".join(out)


def bars_svg(labels: list[str], values: list[float], colours: list[str], xlabel: str, width: int = 440) -> str:
    """Horizontal bars on a log axis (values spanning decades), each labelled with its value."""
    left, right, row = min(300, 16 + int(6.2 * max((len(l) for l in labels), default=4))), 60, 18
    height = row * len(labels) + 34
    pw = width - left - right
    x0, x1 = _log_range(values)
    x0 -= 1  # room so the smallest bar is visible

    def px(v):
        return left + (math.log10(v) - x0) / (x1 - x0) * pw

    out = [f'<svg class="plot" viewBox="0 0 {width} {height}" width="{width}" height="{height}" {_FONT}>']
    for e in range(int(x0), int(x1) + 1):
        x = px(10.0 ** e)
        out.append(f'<line x1="{x:.1f}" y1="4" x2="{x:.1f}" y2="{height - 28}" stroke="#e4e4e4"/>'
                   f'<text x="{x:.1f}" y="{height - 16}" text-anchor="middle">{_decade_label(e)}</text>')
    for i, (label, v, c) in enumerate(zip(labels, values, colours)):
        y = 4 + i * row
        out.append(f'<text x="{left - 6}" y="{y + 12}" text-anchor="end">{escape(label)}</text>')
        if v > 0 and math.isfinite(v):
            out.append(f'<rect x="{left}" y="{y + 2}" width="{max(px(v) - left, 1):.1f}" height="{row - 5}" fill="{c}">'
                       f'<title>{escape(label)}: {_fmt(v)}</title></rect>'
                       f'<text x="{px(v) + 4:.1f}" y="{y + 12}">{_fmt(v)}</text>')
        else:
            out.append(f'<text x="{left + 4}" y="{y + 12}" fill="#888">n/a</text>')
    out.append(f'<text x="{left + pw / 2}" y="{height - 3}" text-anchor="middle">{escape(xlabel)}</text></svg>')
    return "".join(out)


def trend_svg(series: list[dict], runs: list[str], ylabel: str, width: int = 440, height: int = 220) -> str:
    """Values over successive runs (x: run index, oldest left), log y axis; ``series`` as in `loglog_svg`
    with ``x`` holding run indices into ``runs``."""
    left, right, top, bottom = 56, 12, 10, 34
    pw, ph = width - left - right, height - top - bottom
    y0, y1 = _log_range([y for s in series for y in s["y"]])
    n = max(len(runs) - 1, 1)

    def px(i):
        return left + i / n * pw

    out, py = _log_y_frame(width, height, left, top, pw, ph, y0, y1)
    step = max(1, len(runs) // 6)
    for i in range(0, len(runs), step):
        anchor = "start" if i == 0 else "end" if i == len(runs) - 1 else "middle"
        out.append(f'<text x="{px(i):.1f}" y="{top + ph + 14}" text-anchor="{anchor}">{escape(runs[i][:10])}</text>')
    out.append(f'<text transform="translate(12 {top + ph / 2}) rotate(-90)" text-anchor="middle">{escape(ylabel)}</text>')
    for s in series:
        pts = [(i, y) for i, y in zip(s["x"], s["y"]) if y > 0 and math.isfinite(y)]
        if not pts:
            continue
        label = escape(s["label"])
        out.append(f'<g class="series"><title>{label}</title><polyline fill="none" stroke="{s["colour"]}" stroke-width="1.6" '
                   f'points="{" ".join(f"{px(i):.1f},{py(y):.1f}" for i, y in pts)}"/>')
        out.extend(f'<circle cx="{px(i):.1f}" cy="{py(y):.1f}" r="2.4" fill="{s["colour"]}">'
                   f'<title>{label} · {escape(runs[i])}: {_fmt(y)}</title></circle>' for i, y in pts)
        out.append("</g>")
    out.append("</svg>")
    return "".join(out)
