"""The report opened in real headless Chromium (Debian's /usr/bin/chromium, driven by Playwright).

One report is written for the module: two scenes, one named ``<script>alert(1)</script>``,
against a baseline run, with a variance regression injected on embree · mis-uniform.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from reports.site import write_site
from suites.store import Store
from tests.test_report_data import add_run

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).with_name("artifacts")
XSS = "<script>alert(1)</script>"

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason=f"no Chromium at {CHROMIUM} (install Debian's chromium)")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    store = Store(root / "bssrdf.sqlite")
    add_run(store, "base", seed=1, scenes=("sphere", XSS), started_at="2026-12-01T00:00:00")
    add_run(store, "night", seed=2, scenes=("sphere", XSS), started_at="2026-12-02T00:00:00",
            variance_factor={("embree", "mis-uniform/mis/all"): 1.5})
    store.close()
    index, comparison = write_site(root / "bssrdf.sqlite", "night", root / "site", baseline="previous",
                                   benchmarks_dir=root / "none")
    return index, comparison


@pytest.fixture(scope="module")
def chromium():
    """One headless Chromium for the module (Playwright's sync API allows one running instance)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM))
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def page(report, chromium):
    pg = chromium.new_page(viewport={"width": 1500, "height": 1100})
    pg.problems, pg.dialogs = [], []
    pg.on("console", lambda m: m.type in ("error", "warning") and pg.problems.append(m.text))
    pg.on("pageerror", lambda e: pg.problems.append(str(e)))
    pg.on("requestfailed", lambda r: pg.problems.append(f"failed to load {r.url}"))
    pg.on("dialog", lambda d: (pg.dialogs.append(d.message), d.dismiss()))
    pg.goto(report[0].as_uri())
    pg.wait_for_function("window.BENCH && window.BENCH.ready", timeout=20_000)
    yield pg
    pg.close()


def test_no_console_errors_and_every_image_loads(page):
    """Every <img> decoded with a size, every panel canvas drawn, nothing logged as an error."""
    images = page.eval_on_selector_all("img", "els => els.map(e => [e.src, e.complete && e.naturalWidth > 0])")
    assert images and all(ok for _, ok in images), images
    canvases = page.eval_on_selector_all(".panel canvas", "els => els.map(e => e.dataset.ready === '1')")
    assert len(canvases) == 2 * (4 * 5 + 1) and all(canvases)  # 4 rows x 5 columns (FLIP last) + flip view
    assert page.problems == []


def test_screenshot_of_the_grid_with_its_colour_bar(page):
    """Screenshots of the top of the page (the grids with their colour bars) and of the whole page are
    saved under tests/artifacts/ (the zoom test adds report-zoomed.png)."""
    ARTIFACTS.mkdir(exist_ok=True)
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=str(ARTIFACTS / "report.png"))
    page.screenshot(path=str(ARTIFACTS / "report-full.png"), full_page=True)
    assert (ARTIFACTS / "report.png").stat().st_size > 10_000


def test_wheel_on_one_panel_zooms_every_panel_of_its_grid(page):
    """A scripted wheel event over one variance panel changes the view of all the grid's panels (and the
    flip view) to the same transform; the other scene's grid is untouched."""
    grid = page.locator("section.scene").first
    panel = grid.locator('.panel[data-kind="var"]').nth(1)
    panel.scroll_into_view_if_needed()
    box = panel.bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.7, box["y"] + box["height"] * 0.4)
    page.mouse.wheel(0, -400)
    page.wait_for_timeout(100)
    views = grid.locator(".panel .view").evaluate_all("els => els.map(e => e.style.transform)")
    assert len(views) == 21 and len(set(views)) == 1 and "scale(" in views[0], views
    assert float(re.search(r"scale\(([\d.]+)\)", views[0]).group(1)) > 1.5
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "report-zoomed.png"))
    other = page.locator("section.scene").nth(1).locator(".panel .view").evaluate_all("els => els.map(e => e.style.transform)")
    assert all("scale" not in t or "scale(1)" in t for t in other)


def test_hover_shows_the_pixel_in_every_row_and_keys_flip(page):
    """Hovering a pixel fills one line per grid row with its values; key 3 flips the large view to row 3."""
    grid = page.locator("section.scene").first
    box = grid.locator('.panel[data-kind="mean"]').first.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    rows = grid.locator(".pixel-values tr").evaluate_all("els => els.map(e => e.innerText)")
    assert len(rows) == 1 + 4 and all(re.search(r"\d\.\d", r) for r in rows[1:]), rows
    page.keyboard.press("3")
    assert grid.locator(".flip-title").inner_text().startswith("3: ")


def test_script_in_a_scene_name_renders_as_text(page, report):
    """The scene named ``<script>alert(1)</script>`` is shown literally and never runs: no dialog, no
    script element outside the page's own, and the raw name is absent from the HTML source."""
    titles = page.locator("section.scene h3").all_inner_texts()
    assert any(t.startswith(XSS) for t in titles), titles
    assert page.dialogs == []
    scripts = page.eval_on_selector_all("script", "els => els.map(e => e.getAttribute('src'))")
    assert all(s and (s.startswith("static/") or s.startswith("data/")) for s in scripts), scripts
    assert XSS not in report[0].read_text()


def test_the_injected_regression_is_shown_red(page, report):
    """The banner is red and the regression rows are marked, one per flagged change."""
    assert "bad" in page.locator("#regression-banner").get_attribute("class")
    flagged = page.locator("#regressions > table.changes tbody tr.regression").count()
    assert flagged == len(report[1].regressions) > 0


FIRST_LOOK_SUITE = """
name = "first-look"
seeds = [0]
resolution = [24, 24]

[[groups]]
name = "axis-and-weight-mis"
scenes = ["plane", "sphere"]
implementations = ["embree"]
profiles = ["gaussian:v=0.01", "skin"]
strategies = ["normal/mis/all", "mis-uniform/mis/all", "mis-uniform/single/all"]
spp = [32]

[[groups]]
name = "figure1-axis"
scenes = ["sphere"]
implementations = ["embree"]
profiles = ["gaussian:v=0.1"]
strategies = ["normal/mis/all", "mis-uniform/mis/all"]
spp = [25]
resolution = [64, 64]
compare = "none"

[[groups]]
name = "figure1-weight"
scenes = ["sphere"]
implementations = ["embree"]
profiles = ["skin"]
strategies = ["mis-uniform/single/all", "mis-uniform/mis/all"]
spp = [16]
resolution = [64, 64]
compare = "none"
"""
VIEWPORTS = {"desktop": (1500, 1100), "narrow": (420, 900)}


@pytest.fixture(scope="module")
def first_look(tmp_path_factory):
    """The report of a real run (the fast path) holding Figure 1's four jobs and pairs for the claims."""
    from tests.cli import bench

    root = tmp_path_factory.mktemp("first-look")
    (root / "first-look.toml").write_text(FIRST_LOOK_SUITE)
    done = bench("run", root / "first-look.toml", "--store", root / "bssrdf.sqlite", "--workers", "1", "--json")
    assert done.returncode == 0, done.stderr
    return Path(__import__("json").loads(done.stdout)["report"])


@pytest.mark.parametrize("name", VIEWPORTS)
def test_first_look_shows_the_verdicts_figure1_and_the_claims_without_a_paragraph(first_look, chromium, name):
    """At desktop and narrow widths: the verdict line comes first, then Figure 1 (its picture loaded, both
    ratios beneath), then the claims, each a card with a plot and its numbers folded away; at desktop
    width all three start in the first screen. No block of text above the claims is longer than four
    lines (the run's metadata at 420 px); none of it reaches past the window's right edge (the grids
    below may). Screenshots: tests/artifacts/report-first-look-desktop.png and -narrow.png."""
    width, height = VIEWPORTS[name]
    pg = chromium.new_page(viewport={"width": width, "height": height})
    try:
        problems = []
        pg.on("pageerror", lambda e: problems.append(str(e)))
        pg.on("requestfailed", lambda r: problems.append(f"failed to load {r.url}"))
        pg.goto(first_look.as_uri())
        pg.wait_for_function("window.BENCH && window.BENCH.ready", timeout=20_000)
        ARTIFACTS.mkdir(exist_ok=True)
        pg.screenshot(path=str(ARTIFACTS / f"report-first-look-{name}.png"))
        top = {sel: pg.locator(sel).first.bounding_box()["y"]
               for sel in ("#verdict-line", "figure.figure1 img", "article.claim")}
        assert top["#verdict-line"] < top["figure.figure1 img"] < top["article.claim"]
        if name == "desktop":
            assert top["article.claim"] < height
        line = pg.locator("#verdict-line").inner_text()
        assert re.fullmatch(r"\d+ jobs · 0 failed · .+ · \d+ no bias detected · \d+ not testable( \(.+\))?", line), line
        assert pg.locator("figure.figure1 img").evaluate("e => e.complete && e.naturalWidth > 600")
        assert pg.locator("figure.figure1 figcaption").inner_text().count("[") == 2  # two ratios, intervals
        cards = pg.locator("article.claim")
        assert cards.count() >= 7 and pg.locator("article.claim figure.evidence svg").count() >= 3
        assert pg.locator("article.claim details[open]").count() == 0
        above = pg.eval_on_selector_all("main p", """(ps) => { const claims = document.querySelector('article.claim');
            return ps.filter(p => p.compareDocumentPosition(claims) & Node.DOCUMENT_POSITION_FOLLOWING)
                     .map(p => p.getBoundingClientRect().height / parseFloat(getComputedStyle(p).lineHeight)); }""")
        assert max(above) <= 4.5, above
        wide = pg.eval_on_selector_all("#verdict-line, .meta, #figure1 *, #claims *", """(els) => els.filter(
            e => e.getBoundingClientRect().right > window.innerWidth + 1).map(e => e.tagName + '.' + e.className)""")
        assert wide == []
        assert problems == []
    finally:
        pg.close()
