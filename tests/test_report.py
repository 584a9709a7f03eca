"""The report's sections and command, read from the written HTML (no browser: see test_report_browser)."""

from __future__ import annotations

import json
import pickle
import re

import numpy as np
import pandas as pd
import pytest
from markupsafe import escape
from matplotlib import colormaps
from PIL import Image

from reports.html.history import history_section
from reports.images import bias_map
from reports.site import build_page, report_context, resolve_baseline, write_site
from suites.store import Store
from tests.cli import bench
from bssrdf_api.errors import InputError
from bssrdf_api.exr import write_exr
from tests.test_report_data import add_run, exact_image, render

HOSTILE = '<img src=x onerror="alert(1)">'


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A stability run (one job refused with a hostile message) with a peer strategy and a fit summary."""
    root = tmp_path_factory.mktemp("site")
    store = Store(root / "bssrdf.sqlite")
    add_run(store, "stab", seed=1, suite="stability", scenes=("corner",), spps=(16,),
            strategies=("mis-uniform/mis/all", "pbrt-v3"),
            failed=[("corner", "embree", "mis-uniform/mis/all@1e6", f"InputError: float32 cannot resolve {HOSTILE}")])
    store.close()
    (root / "profile-fit").mkdir()
    (root / "profile-fit" / "fit.json").write_text(json.dumps({"sphere": {"rel_error": 0.012, HOSTILE: 1}}))
    exact, mask = exact_image()  # a model-error directory as `bssrdf-bench model-error --out` writes it
    for name, seed in (("ground_truth", 1), ("bssrdf", 2)):
        write_exr(root / "model-error" / "plane" / f"{name}.exr", render(exact, mask, 64, np.random.default_rng(seed)).channels(), {})
    (root / "model-error" / "summary.json").write_text(json.dumps(
        {"medium": "sigma_t=20", "strategy": "mis-uniform/mis/all", "spp": 64, "bssrdf_spp": 64,
         "scenes": {"plane": {"relmse": 0.004, "max_error_pixel": [3, 4]}}}))
    index, _ = write_site(root / "bssrdf.sqlite", "stab", root / "out", benchmarks_dir=root / "none")
    return root, index.read_text()


def test_stability_peers_and_fit_sections_render_their_data(site):
    """The hard-case table, the peers table with a sentence for the biased pbrt-v3, and the fit JSON as a table."""
    _, html = site
    stability = html[html.index('id="stability"'):html.index('id="peers"')]
    assert "refused" in stability and "float32 cannot resolve" in stability
    peers = html[html.index('id="peers"'):html.index('id="benchmarks"')]
    assert "pbrt-v3" in peers and "Measured deviations" in peers
    fit = html[html.index('id="fit"'):html.index('id="regressions"')]
    assert "rel_error" in fit and "0.012" in fit
    assert "model error against sigma_t=20" in fit and fit.count('class="panel"') == 5 + 2  # the ground truth has no error or FLIP maps


def test_text_from_files_is_escaped_everywhere(site):
    """An error message and a JSON key carrying markup appear only escaped; the raw tag never."""
    _, html = site
    assert HOSTILE not in html
    assert html.count(str(escape(HOSTILE))) >= 3  # stability, failed jobs, fit


def test_commit_subject_is_escaped():
    """A commit message from git is text, not markup."""
    out = history_section([({"run_id": "r", "git_commit": "abc"}, pd.DataFrame({"status": []}))],
                          {"abc": "<script>x()</script>"})
    assert "<script>" not in out and "&lt;script&gt;x()&lt;/script&gt;" in out


def test_bad_input_exits_2_and_keeps_the_old_report(site):
    """An unknown baseline is one line on stderr, exit 2, and the site already written is left as it was."""
    root, html = site
    done = bench("report", "stab", "--baseline", "nope", "--store", root / "bssrdf.sqlite", "--out", root / "out")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "nope" in done.stderr
    assert (root / "out" / "index.html").read_text() == html
    missing = bench("report", "x", "--store", root / "absent.sqlite", "--out", root / "o2")
    assert missing.returncode == 2 and not (root / "o2").exists()


def test_bias_map_finds_the_darkened_quarter_and_nothing_else():
    """On an unbiased 1024-spp render no pixel is significant (family-wise rate 1%, fixed seed); with the right
    quarter darkened by 30% most of that quarter is flagged too dark and nothing outside it.
    Catches: a map without the Šidák correction (about 1% of 1,000+ pixel-channels flagged at random)
    or one that ignores the sign."""
    exact, mask = exact_image()
    rng = np.random.default_rng(5)
    fair = render(exact, mask, 1024, rng)
    assert not bias_map(fair.mean, fair.var, exact, mask, spp=1024).sign.any()
    dark = render(exact, mask, 1024, rng, darken=True)
    sign = bias_map(dark.mean, dark.var, exact, mask, spp=1024).sign
    quarter = np.zeros_like(mask)
    quarter[:, 3 * mask.shape[1] // 4:] = True
    lit = quarter & mask & (exact[..., 0] > 0.05)
    assert (sign[~quarter] == 0).all() and (sign[lit] == -1).mean() > 0.5


def test_colour_maps_are_matplotlibs_tables(site):
    """The page's colour tables (``data/colour-maps.js``) and colour bars (``static/cbar-*.png``) are
    matplotlib's viridis and reversed RdBu entry for entry (``colormap(i)`` for integer ``i`` reads
    matplotlib's own table). Catches: viridis interpolated between 11 stops (off by up to 13/255, the
    previous table) or the error map's direction flipped (positive errors blue)."""
    root, _ = site
    text = (root / "out" / "data" / "colour-maps.js").read_text()
    maps = json.loads(text[text.index("=") + 1:].strip().rstrip(";"))
    for page_name, mpl_name in (("viridis", "viridis"), ("rdbu", "RdBu_r")):
        cmap = colormaps[mpl_name]
        expected = np.round(cmap(np.arange(cmap.N))[:, :3] * 255)
        assert np.array_equal(np.reshape(maps[page_name], (-1, 3)), expected)
        bar = np.asarray(Image.open(root / "out" / "static" / f"cbar-{page_name}.png"))
        assert np.array_equal(bar[0], expected) and (bar == bar[:1]).all()
    assert np.reshape(maps["rdbu"], (-1, 3))[-1, 0] > 100 > np.reshape(maps["rdbu"], (-1, 3))[-1, 2]  # positive: red


def test_previous_baseline_is_the_newest_complete_run(tmp_path):
    """`--baseline previous` skips a run killed half-way (still 'running') and an interrupted one: a
    partial run as the baseline would compare the night with a fraction of its jobs."""
    store = Store(tmp_path / "s.sqlite")
    for run_id, status in (("night-a", "complete"), ("night-b", "interrupted"), ("night-c", "running"),
                           ("night-d", "complete")):
        store.start_run(run_id, "night", "digest", {})
        if status != "running":
            store.set_run_status(run_id, status, ended=True)
    assert resolve_baseline(store, store.run("night-d"), "previous") == "night-a"
    assert resolve_baseline(store, store.run("night-a"), "previous") is None


def test_a_skewed_job_reads_not_testable_skewed():
    """A job the skewness guard held back (no verdict, skewness above `SKEWNESS_MAX`) says so, and in its
    tooltip the spp at which it would be testable (g falls as 1/sqrt(spp): 25x at 5x the guard); a
    verdict is shown as it is, "no" with the run-level MDB."""
    from metrics.bias import SKEWNESS_MAX
    from reports.html.templates import environment

    cells = environment().from_string('{% from "macros.html" import verdict %}'
                                      "{{ verdict(skewed) }}|{{ verdict(unbiased) }}|{{ verdict(biased) }}")
    skewed, unbiased, biased = cells.render(
        skewed={"spp": 16, "bias": 0.1, "bias_skewness": 5 * SKEWNESS_MAX, "bias_effective": 500.0},
        unbiased={"spp": 16, "bias_p_sidak": 0.3, "bias_detected": 0.0, "bias_mdb_run": 0.012, "bias_effective": 500.0},
        biased={"spp": 16, "bias_p_sidak": 1e-9, "bias_detected": 1.0, "bias_mdb": 0.01}).split("|")
    assert "not testable: skewed (g = 0.5)" in skewed and "testable with about 400 spp" in skewed
    assert "no (MDB 1.20%)" in unbiased and ">biased<" in biased


def test_every_reason_for_not_testable_is_counted_with_its_remedy():
    """The headline and "At a glance" count the jobs held back by each reason, the broken ones among
    the failures; each held-back job says what would make it testable."""
    import pandas as pd

    from reports.html.header import verdict_line
    from reports.html.tables import glance_row

    base = {"impl": "embree", "scene": "slab", "status": "ok", "spp": 64, "bias": 0.0, "exact_path": "cache/x.exr"}
    rows = [dict(base, strategy="skew", bias_skewness=0.2, bias_effective=900.0),
            dict(base, strategy="inf", bias_p_sidak=0.5, variance_finite=0.0),
            dict(base, strategy="few", bias_p_sidak=0.9, bias_detected=0.0, bias_effective=2.5),
            dict(base, strategy="dark", bias_effective=0.0, bias_constant=0.0),
            dict(base, strategy="noref", bias=float("nan"), exact_path=None),
            dict(base, strategy="one", spp=1),
            dict(base, impl="point-cloud", strategy="point-cloud", spp=1, relative_error=0.0344,
                 exact_path="cache/exact/x.exr", params={"spacing": 0.04, "epsilon": 0.0}),
            dict(base, strategy="nan", broken_nan=3.0, broken_inf=1.0),
            dict(base, strategy="black", bias_p_sidak=1e-44, bias_detected=1.0, bias_constant=480.0, bias_effective=0.0),
            dict(base, strategy="fine", bias_p_sidak=0.4, bias_detected=0.0, bias_mdb_run=0.02, bias_effective=1e4),
            dict(base, strategy="crash", status="failed")]
    g = glance_row(0, "slab", [pd.Series(r) for r in rows])
    assert g["failed"] == 2 and g["broken"] == ["embree · nan: broken: 3 NaN, 1 Inf pixels"]
    assert g["biased"] == ["embree · black"] and g["untestable_count"] == 6
    assert list(g["untestable"]) == ["skewed", "variance not finite", "too few effective samples", "no light",
                                     "no variance", "no reference"]
    assert "thinner object" in g["untestable"]["no light"][0]
    assert "at least 2 spp" in g["untestable"]["no variance"][0]
    assert "about 256 spp" in g["untestable"]["skewed"][0] and "about 256 spp" in g["untestable"]["too few effective samples"][0]
    line = " · ".join(item["text"] for item in verdict_line(pd.DataFrame(rows)))
    for text in ("2 biased, all known biases", "1 no bias detected", "2 failed (1 broken", "6 not testable", "skewed 1",
                 "variance not finite 1", "too few effective samples 1", "no light 1", "no variance 1", "no reference 1"):
        assert text in line, (text, line)


def test_the_page_is_the_same_whether_its_parts_are_built_in_one_process_or_two(tmp_path):
    """`build_page` on two spawned processes gives the page of one, comparison and data scripts included
    (plots compared up to their id prefixes, a hash of the SVG text that holds its date)."""
    store = Store(tmp_path / "bssrdf.sqlite")
    add_run(store, "base", seed=1, started_at="2026-12-01T00:00:00")
    add_run(store, "night", seed=2, started_at="2026-12-02T00:00:00", variance_factor={("embree", "normal/mis/all"): 3.0})
    pages = []
    for processes in (1, 2):
        ctx = report_context(store, "night", "previous", None, [], 0.01)
        html = build_page(ctx, processes)
        pages.append((re.sub(r"p[0-9a-f]{8}-", "", re.sub(r"written[^<]*", "", html)), ctx.scripts,
                      [(c.subject, c.test, c.p, c.significant) for c in ctx.comparison.changes]))
    store.close()
    assert pages[0] == pages[1] and pages[0][2]


def test_an_input_error_crosses_a_process_boundary_whole():
    """A section built in another process that refuses its input reaches the CLI as the same one-line
    error: InputError pickles with its field and problem (API 1.4)."""
    error = pickle.loads(pickle.dumps(InputError("EXR cache/x.exr", "cannot be read (truncated)")))
    assert (type(error), error.field, error.problem, str(error)) == \
        (InputError, "EXR cache/x.exr", "cannot be read (truncated)", "EXR cache/x.exr: cannot be read (truncated)")
