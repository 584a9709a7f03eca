"""The report's plots, drawn by matplotlib and embedded as inline SVG (the page stays offline).

`svg` turns a figure into markup for the page: text stays text
(``svg.fonttype = none``), ids are made unique per plot so several plots share
a page, and each mark named in ``tooltips`` gets an SVG ``<title>`` with its
numbers, so a value can be read off the page by hovering. Labels are
matplotlib's text, XML-escaped by its SVG writer.
"""

from __future__ import annotations

import functools
import hashlib
import io
import math
import re
import xml.etree.ElementTree as ET

import matplotlib
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogFormatter
from markupsafe import Markup

SVG_NS, XLINK_NS = "http://www.w3.org/2000/svg", "http://www.w3.org/1999/xlink"
ET.register_namespace("", SVG_NS)
ET.register_namespace("xlink", XLINK_NS)
STYLE = {"svg.fonttype": "none", "svg.hashsalt": "bssrdf-bench", "font.size": 8,
         "font.family": ["DejaVu Sans", "sans-serif"], "axes.grid": True, "grid.color": "0.9",
         "axes.axisbelow": True}
PALETTE = [to_hex(c) for c in matplotlib.colormaps["tab10"].colors]  # Tableau 10: distinct on white and in print
WIDTH = 4.6  # inches at 96 px: about the 440 px the report's figures are laid out for


def colour(i: int) -> str:
    """The ``i``-th colour of the palette (cycling), as ``#rrggbb``."""
    return PALETTE[i % len(PALETTE)]


def styled(plot):
    """``plot`` drawn in the report's `STYLE` (matplotlib reads it as the figure and axes are made)."""
    @functools.wraps(plot)
    def draw(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return plot(*args, **kwargs)
    return draw


def figure(height: float) -> Figure:
    """A white figure `WIDTH` wide and ``height`` inches high."""
    return Figure(figsize=(WIDTH, height), dpi=96, layout="constrained")


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade(x: float, _pos=None) -> str:
    """A log axis' major tick as ``10⁻³``, in plain text: matplotlib's mathtext labels are parsed by
    pyparsing at every draw, a quarter of a plot's time."""
    e = math.log10(x) if x > 0 else math.nan
    if math.isfinite(e) and abs(e - round(e)) < 1e-9:
        return "10" + str(round(e)).translate(_SUPERSCRIPT)
    return f"{x:g}"


class _MinorLog(LogFormatter):
    """The minor ticks matplotlib labels (only on an axis spanning few decades), as plain numbers."""

    def __call__(self, x, pos=None):
        return f"{x:g}" if super().__call__(x, pos) else ""


def _log_ticks(axis) -> None:
    """Plain-text labels on a log axis: decades as `_decade`, minor ticks as `_MinorLog`."""
    axis.set_major_formatter(FuncFormatter(_decade))
    axis.set_minor_formatter(_MinorLog(labelOnlyBase=False))


def _finite_positive(*values) -> bool:
    return all(v > 0 and math.isfinite(v) for v in values)


@styled
def svg(fig: Figure, tooltips: dict[str, list[str]] | None = None) -> Markup:
    """``fig`` as an inline ``<svg class="plot">``.

    ``tooltips`` maps an artist's gid to the texts of its marks, in order: the markers of a
    `Line2D` (its ``<use>`` elements) or the one shape of a patch.
    """
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    text = buf.getvalue()
    root = ET.fromstring(text)
    root.remove(root.find(f"{{{SVG_NS}}}metadata"))
    prefix = "p" + hashlib.sha1(text.encode()).hexdigest()[:8]
    _prefix_ids(root, prefix)
    for el in root.iter():  # matplotlib's indentation: a third of the text, none of the picture
        el.text = el.text if el.text and el.text.strip() else None
        el.tail = el.tail if el.tail and el.tail.strip() else None
    root.set("class", "plot")
    for gid, titles in (tooltips or {}).items():
        group = root.find(f".//*[@id='{prefix}-{gid}']")
        marks = list(group.iter(f"{{{SVG_NS}}}use")) or [group]
        for mark, title in zip(marks, titles):
            tip = ET.Element(f"{{{SVG_NS}}}title")
            tip.text = title
            mark.insert(0, tip)
    return Markup(ET.tostring(root, encoding="unicode"))


def _prefix_ids(root: ET.Element, prefix: str) -> None:
    """Every id of the plot (and each reference to one) prefixed, so plots on one page never share an id."""
    href = f"{{{XLINK_NS}}}href"
    for el in root.iter():
        if "id" in el.attrib:
            el.set("id", f"{prefix}-{el.get('id')}")
        if el.get(href, "").startswith("#"):
            el.set(href, f"#{prefix}-{el.get(href)[1:]}")
        for name in ("clip-path", "mask"):
            if name in el.attrib:
                el.set(name, re.sub(r"url\(#([^)]*)\)", rf"url(#{prefix}-\1)", el.get(name)))


@styled
def loglog_svg(series: list[dict], xlabel: str, ylabel: str) -> Markup:
    """Curves ``y(x)`` on log-log axes, a marker per point.

    Parameters
    ----------
    series : list of dict
        Each ``{"label", "x", "y", "colour"}`` and optionally ``"notes"`` (text added to each
        point's tooltip); points with non-positive or non-finite values are dropped.
    xlabel, ylabel : str
        Axis titles.
    """
    fig = figure(3.1)
    ax = fig.add_subplot(xscale="log", yscale="log", xlabel=xlabel, ylabel=ylabel)
    _log_ticks(ax.xaxis)
    _log_ticks(ax.yaxis)
    tips = {}
    for k, s in enumerate(series):
        notes = s.get("notes") or [""] * len(s["x"])
        pts = [(x, y, n) for x, y, n in zip(s["x"], s["y"], notes) if _finite_positive(x, y)]
        if not pts:
            continue
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=s["colour"], lw=1.5, marker="o", ms=3.5,
                gid=f"series-{k}", label=s["label"])
        tips[f"series-{k}"] = [f"{s['label']}: {xlabel} {x:.3g}, {ylabel} {y:.3g}{n}" for x, y, n in pts]
    return svg(fig, tips)


@styled
def bars_svg(labels: list[str], values: list[float], colours: list[str], xlabel: str) -> Markup:
    """Horizontal bars on a log axis (values spanning decades), each labelled with its value; a row
    whose value is not positive and finite reads ``n/a``."""
    fig = figure(0.6 + 0.22 * max(len(labels), 1))
    ax = fig.add_subplot(xscale="log", xlabel=xlabel)
    _log_ticks(ax.xaxis)
    ok = [_finite_positive(v) for v in values]
    lowest = min((v for v, good in zip(values, ok) if good), default=1.0) / 10  # bars start a decade below
    tips = {}
    for i, (label, v, c, good) in enumerate(zip(labels, values, colours, ok)):
        if good:
            ax.barh(i, v - lowest, left=lowest, color=c, height=0.7, gid=f"bar-{i}")
            ax.annotate(f"{v:.3g}", (v, i), xytext=(3, 0), textcoords="offset points", va="center")
            tips[f"bar-{i}"] = [f"{label}: {v:.3g}"]
        else:
            ax.annotate("n/a", (lowest, i), xytext=(3, 0), textcoords="offset points", va="center", color="0.5")
    ax.set_yticks(range(len(labels)), labels)
    ax.set_ylim(len(labels) - 0.5, -0.5)
    ax.set_xlim(left=lowest)
    ax.grid(False, axis="y")
    ax.margins(x=0.15)
    return svg(fig, tips)


@styled
def trend_svg(series: list[dict], runs: list[str], ylabel: str) -> Markup:
    """Values over successive runs (x: run index, oldest left) on a log y axis; ``series`` as in
    `loglog_svg` with ``x`` holding indices into ``runs`` (at most six of which label the axis)."""
    fig = figure(2.3)
    ax = fig.add_subplot(yscale="log", ylabel=ylabel)
    _log_ticks(ax.yaxis)
    tips = {}
    for k, s in enumerate(series):
        pts = [(i, y) for i, y in zip(s["x"], s["y"]) if _finite_positive(y)]
        if not pts:
            continue
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=s["colour"], lw=1.3, marker="o", ms=3,
                gid=f"series-{k}")
        tips[f"series-{k}"] = [f"{s['label']} · {runs[i]}: {y:.3g}" for i, y in pts]
    ticks = list(range(0, len(runs), max(1, len(runs) // 6)))
    ax.set_xticks(ticks, [runs[i][:10] for i in ticks])
    ax.set_xlim(-0.3, max(len(runs) - 1, 1) + 0.3)
    return svg(fig, tips)


@styled
def ratios_svg(categories: list[str], series: list[dict], ylabel: str) -> Markup:
    """Ratios with ±2 standard-error bars per category (x), one offset column per series, and the line 1.

    Parameters
    ----------
    categories : list of str
        The x labels, in order (repeats are shown once).
    series : list of dict
        Each ``{"label", "points"}`` with ``points`` a list of ``(category, ratio, stderr)``.
    ylabel : str
        The y axis title.
    """
    names = list(dict.fromkeys(categories))
    fig = figure(2.8)
    ax = fig.add_subplot(ylabel=ylabel)
    ax.axhline(1.0, color="0.4", lw=0.8)
    width = 0.8 / max(len(series), 1)
    tips = {}
    for k, s in enumerate(series):
        pts = [(names.index(c) - 0.4 + width * (k + 0.5), v, e) for c, v, e in s["points"] if math.isfinite(v)]
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[2 * p[2] for p in pts], fmt="o", ms=3.5,
                    color=colour(k), label=s["label"], capsize=2, lw=1, gid=f"ratios-{k}")
        tips[f"ratios-{k}"] = [f"{s['label']} · {c}: {v:.4g} ± {e:.2g}" for c, v, e in s["points"] if math.isfinite(v)]
    ax.set_xticks(range(len(names)), names)
    ax.grid(False, axis="x")
    ax.legend(loc="upper left", fontsize=7, frameon=False)
    return svg(fig)
