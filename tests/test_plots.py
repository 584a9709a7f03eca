"""Each plot of the report, read back from its SVG: where the marks are, what their tooltips say.

The SVG is parsed as XML (a malformed plot fails here); positions are matplotlib's
display coordinates, so a wrong axis scale, a dropped point or a lost tooltip shows.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np

from reports.plots import bars_svg, colour, loglog_svg, trend_svg

NS = {"svg": "http://www.w3.org/2000/svg"}
HOSTILE = "<script>alert(1)</script>"


def marks(svg, gid):
    """``(x, y, tooltip)`` of every marker of the line whose gid ends in ``gid``."""
    root = ET.fromstring(str(svg))
    group = next(el for el in root.iter() if el.get("id", "").endswith(f"-{gid}"))
    uses = group.iter(f"{{{NS['svg']}}}use")
    return [(float(u.get("x")), float(u.get("y")), u.find("svg:title", NS).text) for u in uses]


def test_loglog_places_decades_evenly_and_names_every_point():
    """Points a decade apart in x and y land evenly spaced on both axes (a linear axis would bunch them 1 : 10);
    a point with a non-positive value is dropped; each marker's tooltip carries its label, numbers and note."""
    series = [{"label": "embree · mis", "x": [1e-3, 1e-2, 1e-1, 1.0], "y": [1.0, 0.1, 0.01, 0.0], "colour": colour(0),
               "notes": [", 4 spp", ", 16 spp", ", 64 spp", ", 256 spp"]}]
    svg = loglog_svg(series, "wall time (s)", "RMSE")
    pts = marks(svg, "series-0")
    assert len(pts) == 3
    dx, dy = np.diff([p[0] for p in pts]), np.diff([p[1] for p in pts])
    assert np.allclose(dx, dx[0], rtol=1e-3) and dx[0] > 0 and np.allclose(dy, dy[0], rtol=1e-3) and dy[0] > 0
    assert pts[1][2] == "embree · mis: wall time (s) 0.01, RMSE 0.1, 16 spp"


def test_bars_are_log_lengths_and_a_missing_value_reads_na():
    """Bar lengths from the axis start (a decade below the smallest value) are proportional to the decades spanned:
    1e-5 and 1e-3 over a start of 1e-6 give lengths 1 : 3; a zero value has no bar and reads n/a."""
    svg = bars_svg(["a · mis", "b · pbrt (biased)", "c"], [1e-5, 1e-3, 0.0], [colour(i) for i in range(3)], "TTUV")
    root = ET.fromstring(str(svg))
    widths = {}
    for g in root.iter(f"{{{NS['svg']}}}g"):
        m = re.search(r"-bar-(\d)$", g.get("id", ""))
        if m:
            xs = [float(v) for v in re.findall(r"[ML] ([\d.]+) ", g.find("svg:path", NS).get("d"))]
            widths[int(m.group(1))] = (max(xs) - min(xs), g.find("svg:title", NS).text)
    assert sorted(widths) == [0, 1]
    assert abs(widths[1][0] / widths[0][0] - 3) < 1e-3 and widths[1][1] == "b · pbrt (biased): 0.001"
    texts = [t.text for t in root.iter(f"{{{NS['svg']}}}text")]
    assert "n/a" in texts and "c" in texts


def test_trend_puts_runs_at_even_steps_and_names_them():
    """Successive runs are evenly spaced, oldest left; the axis shows the runs' first ten characters and each
    marker's tooltip the whole run name with its value."""
    runs = [f"2026-12-0{i}T00:00:00" for i in range(1, 5)]
    svg = trend_svg([{"label": "reference · mis", "x": [0, 1, 3], "y": [1e-3, 2e-3, 1.5e-3], "colour": colour(1)}],
                    runs, "relMSE")
    pts = marks(svg, "series-0")
    x = [p[0] for p in pts]
    assert np.isclose(x[2] - x[1], 2 * (x[1] - x[0]), rtol=1e-3) and x[1] > x[0]
    assert pts[2][2] == "reference · mis · 2026-12-04T00:00:00: 0.0015"
    texts = [t.text for t in ET.fromstring(str(svg)).iter(f"{{{NS['svg']}}}text")]
    assert "2026-12-01" in texts and "2026-12-04" in texts


def test_labels_are_text_and_two_plots_share_no_id():
    """A label carrying markup is SVG text (escaped), never an element; two plots on one page have disjoint ids,
    and every reference (``href="#…"``, ``url(#…)``) points into its own plot."""
    a = loglog_svg([{"label": HOSTILE, "x": [1, 10], "y": [1, 2], "colour": colour(0)}], HOSTILE, "y")
    b = loglog_svg([{"label": "other", "x": [1, 10], "y": [1, 3], "colour": colour(0)}], "x", "y")
    assert HOSTILE not in a and "&lt;script&gt;" in a
    assert any(t.text == HOSTILE for t in ET.fromstring(str(a)).iter(f"{{{NS['svg']}}}text"))
    ids = [set(re.findall(r'\bid="([^"]+)"', str(s))) for s in (a, b)]
    assert ids[0] and not ids[0] & ids[1]
    for svg, own in zip((a, b), ids):
        refs = set(re.findall(r'href="#([^"]+)"', str(svg))) | set(re.findall(r"url\(#([^)]+)\)", str(svg)))
        assert refs and refs <= own
