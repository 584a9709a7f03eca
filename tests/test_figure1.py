"""`bssrdf-bench figure1` and `reports.figure1`: the talk's Figure 1 from the fast path."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
from PIL import Image

from bssrdf_api.exr import read_exr
from reports.figure1 import PANELS, figure_png, ratios, relvar_map
from tests.cli import bench


def test_figure1_writes_four_panels_their_exrs_and_two_ratios(tmp_path):
    """At 48² the command writes the PNG (panels and maps), one EXR per panel with the panel's strategy
    and spp and the one seed, and the JSON with both ratios, each inside its interval; the ratios print."""
    done = bench("figure1", "--out", tmp_path / "f", "--size", "48", "--seed", "3", "--threads", "1")
    assert done.returncode == 0, done.stderr
    doc = json.loads((tmp_path / "f" / "figure1.json").read_text())
    assert [r["pair"] for r in doc["ratios"]] == ["a/b", "c/d"]
    for r in doc["ratios"]:
        assert r["low"] <= r["ratio"] <= r["high"] and r["ratio"] > 0
        assert f"({r['pair']})" in done.stdout
    for p in PANELS:
        channels, meta = read_exr(tmp_path / "f" / f"{p.letter}.exr")
        assert channels["R"].shape == (48, 48)
        assert (meta["strategy"], int(meta["spp"]), int(meta["seed"])) == (p.strategy, p.spp, 3)
    png = Image.open(tmp_path / "f" / "figure1.png")
    assert png.width >= 4 * 48 and png.height >= 2 * 48


def test_ratios_see_a_noisier_panel_and_refuse_nothing():
    """Synthetic panels: (a) and (c) with twice the variance of (b) and (d) read ×2 in both ratios,
    their intervals covering 2; a panel of equal variance reads ×1 (the control)."""
    rng = np.random.default_rng(0)
    mean = rng.uniform(0.5, 1.0, (32, 32, 3))
    mask = np.ones((32, 32), bool)
    var = rng.uniform(0.01, 0.02, (32, 32, 3))
    img = {k: SimpleNamespace(mean=mean, var=var * (2 if k in "ac" else 1), mask=mask) for k in "abcd"}
    spp = {p.letter: p.spp for p in PANELS}
    axis, weight = ratios(img, spp)
    for r in (axis, weight):
        assert r.low <= 2.0 <= r.high and abs(r.value - 2.0) < 1e-9
    same = {k: SimpleNamespace(mean=mean, var=var, mask=mask) for k in "abcd"}
    assert all(abs(r.value - 1.0) < 1e-9 for r in ratios(same, spp))
    assert np.isnan(relvar_map(SimpleNamespace(mean=mean * 0, var=var, mask=mask), 16)).all()  # nothing lit
    assert figure_png(img, spp, [axis, weight], "synthetic")[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure1_bad_input_is_one_line_and_writes_nothing(tmp_path):
    """A size out of range and an unknown scene: exit 2, one line naming the option, no folder written."""
    for args, field in ((["--size", "2"], "--size"), (["--scene", "nowhere.toml"], "--scene")):
        done = bench("figure1", "--out", tmp_path / "f", *args)
        assert done.returncode == 2 and field in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "f").exists()
