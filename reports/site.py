"""The report: one run of the store as a self-contained static site (works from file://, offline).

``write_report(store_path, run_id, out_dir, baseline=None)`` writes
``out_dir/index.html``, its scripts (``static/``: the viewer, colour bars;
``data/``: one script per comparison grid) and nothing else: no CDN, no
fetch, so the page opens from disk. The directory is built beside
``out_dir`` and renamed into place, so a failed report leaves the old one.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from reports.benchmarks import load_benchmark_files
from reports.html import esc, missing, section
from reports.html.changes import banner, benchmarks_section, regressions_section
from reports.html.grid import colour_maps_js, groups, scene_data, scene_html, scene_js, select_rows
from reports.html.history import history_section
from reports.html.model_error import model_error_grids
from reports.html.speed import speed_section
from reports.html.tables import json_summary, metrics_table, peers_table, stability_table, summary_table
from reports.images import colour_bar_png, load_job_images
from reports.regression import Comparison, benchmark_changes, compare_results, sidak
from bssrdf_api.errors import InputError
from suites.store import Store

STATIC = Path(__file__).with_name("static")
PEER_PREFIXES = ("pbrt", "cycles", "appleseed")
TALK_STRATEGIES = ("mis-uniform/mis/all", "mis-pbrt/mis/all")
HISTORY_RUNS = 30


def _json_column(value):
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def normalise(results: pd.DataFrame) -> pd.DataFrame:
    """The store's results with ``params`` and ``warnings`` parsed from JSON."""
    results = results.copy()
    for col in ("params", "warnings"):
        if col in results:
            results[col] = results[col].map(_json_column)
    return results


def _path(row, key):
    v = row.get(key)
    return v if isinstance(v, str) and v else None


def resolve_baseline(store: Store, run: dict, baseline: str | None) -> str | None:
    """``previous``: the newest run of the same suite started before ``run`` (None if there is none)."""
    if baseline != "previous":
        return baseline
    earlier = [r for r in store.runs(run["suite"]) if (r["started_at"], r["run_id"]) < (run["started_at"], run["run_id"])]
    return earlier[0]["run_id"] if earlier else None


def resolve_run(store: Store, run_id: str, suite: str | None = None) -> str:
    """``latest``: the newest run (of ``suite``, when given); any other id is returned as is."""
    if run_id != "latest":
        return run_id
    runs = store.runs(suite)
    if not runs:
        raise InputError("RUN_ID", f"no runs{f' of suite {suite!r}' if suite else ''} in {store.path}")
    return runs[0]["run_id"]


def commit_subjects(commits) -> dict:
    """Each commit's subject line from git (empty where git or the commit is not there)."""
    out = {}
    for c in {c for c in commits if c}:
        try:
            p = subprocess.run(["git", "log", "-1", "--format=%s", c], capture_output=True, text=True, timeout=5,
                               cwd=Path(__file__).resolve().parents[1])
            out[c] = p.stdout.strip() if p.returncode == 0 else ""
        except (OSError, subprocess.SubprocessError):
            out[c] = ""
    return out


def compare(store: Store, results, baseline_id: str | None, bench_files, alpha: float) -> Comparison | None:
    """Every statistical test of this run against the baseline run (and of the last two benchmark files)."""
    if baseline_id is None:
        return None
    base = normalise(store.results(baseline_id))

    def load(row):
        return load_job_images(store.root, _path(row, "image_path"), _path(row, "exact_path"))

    changes = compare_results(base, results, load)
    if len(bench_files) >= 2:
        changes += benchmark_changes(bench_files[-2][1], bench_files[-1][1])
    return sidak(changes, alpha)


def _header(run: dict, results, baseline_id: str | None, subjects: dict) -> str:
    failed = int((results["status"] != "ok").sum())
    commit = str(run.get("git_commit") or "")
    machine = run.get("machine") or {}
    bits = [f"suite <b>{esc(run['suite'])}</b>", f"run <b>{esc(run['run_id'])}</b>", f"status <b>{esc(run['status'])}</b>",
            f"{esc(run.get('started_at'))} → {esc(run.get('ended_at') or '…')}",
            f"commit <b>{esc(commit[:10])}</b>{' (dirty)' if run.get('git_dirty') else ''} {esc(subjects.get(commit, ''))}",
            f"{len(results)} jobs, <span class='{'bad' if failed else 'good'}'>{failed} failed</span>",
            f"machine {esc(machine.get('node', ''))} · {esc(machine.get('cpus', ''))} CPUs",
            f"Mitsuba variant {esc(run.get('mitsuba_variant') or '—')} ({esc(run.get('mitsuba_variant_reason') or '')})",
            f"baseline <b>{esc(baseline_id or 'none')}</b>"]
    return '<p class="meta">' + " · ".join(bits) + "</p>"


def default_fit_files(store_root: Path) -> list[Path]:
    """Profile-fit and model-error summaries beside the store: ``profile-fit/*.json``,
    ``model-error/summary.json`` and ``model-error/*/summary.json``."""
    found = sorted((store_root / "profile-fit").glob("*.json"))
    found += sorted((store_root / "model-error").glob("summary.json")) + sorted((store_root / "model-error").glob("*/summary.json"))
    return found


def _fit_section(fit_files, first_index: int, alpha: float) -> tuple[str, dict]:
    parts, scripts = [], {}
    for path in fit_files:
        try:
            doc = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            parts.append(f'<p class="bad">{esc(path)}: cannot be read ({esc(exc)})</p>')
            continue
        grids = []
        if isinstance(doc, dict):
            grids, more = model_error_grids(path, doc, first_index + len(scripts), alpha)
            scripts.update(more)
        parts.append(f"<h3>{esc(path)}</h3>{json_summary(doc)}{''.join(grids)}")
    return "".join(parts), scripts


def _stability_jobs(run: dict, results):
    has_case = results["params"].map(lambda p: isinstance(p, dict) and "case" in p)
    return results if run["suite"] == "stability" else results[has_case]


def build_page(store: Store, run_id: str, baseline: str | None, benchmarks_dir, fit_files, alpha: float):
    """The page's HTML, its data scripts ``{name: text}`` and the comparison against the baseline."""
    run = store.run(run_id)
    results = normalise(store.results(run_id))
    baseline_id = resolve_baseline(store, run, baseline)
    if baseline_id is not None:
        store.run(baseline_id, field="--baseline")
    bench_files = load_benchmark_files(benchmarks_dir) if benchmarks_dir else []
    comparison = compare(store, results, baseline_id, bench_files, alpha)
    history = [(r, normalise(store.results(r["run_id"]))) for r in reversed(store.runs(run["suite"])[:HISTORY_RUNS])]
    subjects = commit_subjects([run.get("git_commit")] + [r.get("git_commit") for r, _ in history])

    scripts, grids, tables, speed_groups, glance = {"data/colour-maps.js": colour_maps_js()}, [], [], [], []
    groups_list = groups(results)
    for i, (key, jobs) in enumerate(groups_list):
        rows = select_rows(jobs)
        data = scene_data(rows, store.root, alpha)
        scripts[f"data/scene-{i}.js"] = scene_js(i, data)
        grids.append(scene_html(i, key, rows, data))
        title = " · ".join(k for k in key if k)
        tables.append(f'<h3><a href="#scene-{i}">{esc(title)}</a></h3>{metrics_table(rows)}')
        glance.append((i, title, rows))
        speed_groups.append(((key[0], " · ".join(k for k in key[1:] if k)), jobs, rows))

    peers = {}
    for key, jobs in groups_list:
        rows = [r for r in select_rows(jobs) if str(r["strategy"]).startswith(PEER_PREFIXES) or r["strategy"] in TALK_STRATEGIES]
        if any(str(r["strategy"]).startswith(PEER_PREFIXES) for r in rows):
            peers[(key[0], key[1])] = rows
    stab = _stability_jobs(run, results)
    failed = results[results["status"] != "ok"]
    fits, fit_scripts = _fit_section(fit_files, len(groups_list), alpha)
    scripts.update(fit_scripts)

    nav = ["glance", "grids", "tables", "speed", "fit", "regressions", "stability", "peers", "benchmarks", "history"]
    body = [
        banner(comparison, baseline_id),
        _header(run, results, baseline_id, subjects),
        section("glance", "At a glance", summary_table(glance) if glance else missing("No jobs in this run.")),
        section("grids", "Comparison grids",
                '<p class="dim">Rows: implementation · strategy (the most samples of each). Wheel: zoom, drag: pan '
                '(synced over the grid), double-click or <kbd>r</kbd>: reset; click a panel or press <kbd>1</kbd>–<kbd>9</kbd>'
                ' / <kbd>↑</kbd><kbd>↓</kbd> (row) and <kbd>←</kbd><kbd>→</kbd> (column) to flip the large view; '
                'magenta: NaN or Inf.</p>' + ("".join(grids) or missing("No jobs in this run."))),
        section("tables", "Metrics per scene × strategy",
                '<p class="dim">★ best in its column for the scene (variance and TTUV: among rows with no detected bias). Bias: mean of (img − exact) with its 95% interval; '
                'p: Šidák-corrected over pixel-channels; “biased” at family-wise α = 1%. relMSE ε = 1e-2. '
                'TTUV = mean variance × seconds (lower is better).</p>' + "".join(tables)),
        section("speed", "Speed against error", speed_section(speed_groups) or missing("No convergence series in this run.")),
        section("fit", "Profile fit and model error",
                (fits + '<p class="dim">Grid rows of implementation <code>mitsuba</code> compare the volumetric ground '
                 'truth with the reference they are listed against.</p>') if fits else missing("Not in this run.")),
        section("regressions", "Regressions", regressions_section(comparison, baseline_id)),
        section("stability", "Stability: the hard cases",
                stability_table(stab) if len(stab) else missing("Not in this run (suite stability).")),
        section("peers", "Peer strategies", peers_table(peers) if peers else missing("Not in this run (no pbrt, Cycles or appleseed strategies).")),
        section("benchmarks", "Benchmarks", benchmarks_section(bench_files, comparison)),
        section("history", f"History of suite {run['suite']}", history_section(history, subjects)),
    ]
    if len(failed):
        body.append(section("failed", f"Failed jobs ({len(failed)})", "<ul>" + "".join(
            f'<li><code>{esc(r["job_key"])}</code>: {esc(r["error"])}</li>' for _, r in failed.iterrows()) + "</ul>"))
    data_tags = "".join(f'<script src="{name}"></script>' for name in scripts)
    html = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>bssrdf-bench · {esc(run["suite"])} · '
            f'{esc(run_id)}</title><meta name="viewport" content="width=device-width">'
            f'<link rel="stylesheet" href="static/report.css"></head><body>'
            f'<header class="top"><h1>bssrdf-bench · {esc(run["suite"])}</h1><nav>'
            + "".join(f'<a href="#{n}">{n}</a>' for n in nav) +
            '</nav><div class="controls"><label for="exposure">exposure</label>'
            '<input id="exposure" type="range" min="-10" max="10" step="0.1" value="0">'
            '<span id="exposure-value">0.0</span> EV <kbd>e</kbd>/<kbd>E</kbd></div></header>'
            f'<main>{"".join(body)}<p class="dim">written {esc(datetime.now(timezone.utc).isoformat(timespec="seconds"))} '
            f'by bssrdf-bench report</p></main>'
            f'<script src="static/report.js"></script>{data_tags}</body></html>')
    return html, scripts, comparison


def write_site(store_path, run_id: str, out_dir, baseline: str | None = None, benchmarks_dir=".benchmarks",
               fit_files=None, alpha: float = 0.01) -> tuple[Path, Comparison | None]:
    """Write the report site; return ``(index.html, comparison or None)``.

    Parameters
    ----------
    store_path : path
        The SQLite results store (`suites.store.Store`); must exist.
    run_id : str
        The run to report, or ``latest``.
    out_dir : path
        The site's directory; replaced as a whole.
    baseline : str, optional
        A run id, ``previous`` (the suite's run before this one) or None.
    benchmarks_dir : path, optional
        pytest-benchmark's ``--benchmark-autosave`` directory.
    fit_files : list of path, optional
        JSON summaries of the profile fit and model error (`default_fit_files` when None); a
        ``bssrdf-bench model-error`` summary also shows its per-scene maps.
    alpha : float
        Family-wise false-positive rate of the regression tests and of the per-pixel bias maps.
    """
    out = check_report_dir(out_dir, store_path)
    store = Store(store_path, create=False)
    try:
        run_id = resolve_run(store, run_id)
        if fit_files is None:
            fit_files = default_fit_files(store.root)
        html, scripts, comparison = build_page(store, run_id, baseline, benchmarks_dir, fit_files, alpha)
    finally:
        store.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        (tmp / REPORT_MARKER).write_text("written by bssrdf-bench report; the folder is replaced on the next report\n")
        (tmp / "static").mkdir()
        (tmp / "data").mkdir()
        for name in ("report.js", "report.css"):
            shutil.copyfile(STATIC / name, tmp / "static" / name)
        for cmap in ("viridis", "rdbu"):
            (tmp / "static" / f"cbar-{cmap}.png").write_bytes(colour_bar_png(cmap))
        for name, text in scripts.items():
            (tmp / name).write_text(text, encoding="utf-8")
        (tmp / "index.html").write_text(html, encoding="utf-8")
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            os.replace(out, old)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out / "index.html", comparison


REPORT_MARKER = ".bssrdf-report"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_report_dir(out_dir, store_path) -> Path:
    """The report folder, refused unless it is new or a report folder we wrote: it is replaced
    whole, so it must never be a folder that holds anything else (the store, its images)."""
    out = Path(out_dir).resolve()
    store = Path(store_path).resolve()
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out_dir} is a file, not a folder")
    if store.is_relative_to(out):
        raise InputError("--out", f"{out_dir} holds the results store {store_path}; choose a folder of its own")
    if out.is_dir() and any(out.iterdir()) and not (out / REPORT_MARKER).is_file():
        raise InputError("--out", f"{out_dir} exists and is not a report folder written by bssrdf-bench; "
                                  "choose a new or empty folder")
    return out


def write_report(store_path, run_id: str, out_dir, baseline: str | None = None, **options) -> Path:
    """Write the report of ``run_id`` into ``out_dir`` and return the path of its ``index.html``
    (options as in `write_site`)."""
    return write_site(store_path, run_id, out_dir, baseline, **options)[0]
