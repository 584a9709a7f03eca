"""The report: one run of the store as a self-contained static site (works from file://, offline).

``write_report(store_path, run_id, out_dir, baseline=None)`` writes
``out_dir/index.html``, its scripts (``static/``: the viewer, colour bars;
``data/``: one script per comparison grid) and nothing else: no CDN, no
fetch, so the page opens from disk. The directory is built beside
``out_dir`` and renamed into place, so a failed report leaves the old one.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd
from markupsafe import Markup

from bssrdf_api.errors import InputError
from bssrdf_api.files import current_umask
from reference.strategy import Strategy
from reports.benchmarks import load_benchmark_files
from reports.processes import map_in_processes
from reports.html import missing
from reports.html.calibration import calibration_section
from reports.html.changes import banner, regressions_section
from reports.html.claims import claims_report
from reports.html.figure1 import figure1_section
from reports.html.header import header
from reports.html.context import Group, ReportContext
from reports.html.cycles import cycles_section
from reports.html.grid import colour_maps_js, groups, scene_data, scene_html, scene_js, select_rows
from reports.html.history import history_section
from reports.html.model_error import model_error_grids
from reports.html.noise import noise_section
from reports.html.performance import performance
from reports.html.speed import speed_section
from reports.html.tables import json_summary, metrics_table, peers_table, stability_table, summary_table
from reports.html.templates import render
from reports.images import COLOUR_MAPS, colour_bar_png
from reports.perf_history import Rule
from reports.regression import Comparison, compare_results, sidak
from suites.executors import cpu_count
from suites.store import Store

STATIC = Path(__file__).with_name("static")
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


def resolve_baseline(store: Store, run: dict, baseline: str | None) -> str | None:
    """``previous``: the newest complete run of the same suite started before ``run`` (None if there is
    none): a run killed or interrupted half-way is no baseline."""
    if baseline != "previous":
        return baseline
    earlier = [r for r in store.runs(run["suite"]) if r["status"] == "complete"
               and (r["started_at"], r["run_id"]) < (run["started_at"], run["run_id"])]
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


def compare(ctx: ReportContext) -> Comparison | None:
    """Every statistical test of this run against the baseline run (correctness; timings: `reports.perf_history`)."""
    if ctx.baseline_results is None:
        return None
    changes = compare_results(ctx.baseline_results, ctx.results, ctx.images)
    return sidak(changes, ctx.alpha)


def default_fit_files(store_root: Path) -> list[Path]:
    """Profile-fit and model-error summaries beside the store: ``profile-fit/*.json``,
    ``model-error/summary.json`` and ``model-error/*/summary.json``."""
    found = sorted((store_root / "profile-fit").glob("*.json"))
    found += sorted((store_root / "model-error").glob("summary.json")) + sorted((store_root / "model-error").glob("*/summary.json"))
    return found


def fit_section(ctx: ReportContext) -> Markup:
    """The profile-fit and model-error summaries as tables, with the per-scene maps of a model-error run."""
    if not ctx.fit_files:
        return missing("Not in this run.")
    parts = []
    for path in ctx.fit_files:
        try:
            doc = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            parts.append({"path": path, "error": exc})
            continue
        grids = []
        if isinstance(doc, dict):
            first = len(ctx.groups) + sum(len(p.get("grids", [])) for p in parts)  # after the run's grids
            grids, scripts = model_error_grids(path, doc, first, ctx.alpha)
            ctx.scripts.update(scripts)
        parts.append({"path": path, "summary": json_summary(doc), "grids": grids})
    return render("fit.html", parts=parts)


def glance_section(ctx: ReportContext) -> Markup:
    """Per grid, the most efficient unbiased row and the biased and failed rows."""
    if not ctx.groups:
        return missing("No jobs in this run.")
    return summary_table([(g.index, g.title, g.rows) for g in ctx.groups])


def grids_section(ctx: ReportContext) -> Markup:
    """The comparison grids of the run's groups, each with its data script."""
    grids = []
    for g in ctx.groups:
        data = scene_data(g.rows, ctx.store_root, ctx.alpha)
        ctx.scripts[f"data/scene-{g.index}.js"] = scene_js(g.index, data)
        grids.append(scene_html(g.index, g.key, g.rows, data))
    return render("grids.html", grids=grids)


def tables_section(ctx: ReportContext) -> Markup:
    """The metrics table of each grid."""
    return render("tables.html", tables=[(g, metrics_table(g.rows)) for g in ctx.groups])


def speed_against_error(ctx: ReportContext) -> Markup:
    """Convergence curves and TTUV bars per scene."""
    body = speed_section([((g.key[0], " · ".join(k for k in g.key[1:] if k)), g.jobs, g.rows) for g in ctx.groups])
    return body if body.strip() else missing("No convergence series in this run.")


def stability_section(ctx: ReportContext) -> Markup:
    """The hard cases: every job of a stability run, or the jobs that name a case."""
    results = ctx.results
    has_case = results["params"].map(lambda p: isinstance(p, dict) and "case" in p)
    jobs = results if ctx.run["suite"] == "stability" else results[has_case]
    return stability_table(jobs) if len(jobs) else missing("Not in this run (suite stability).")


def is_peer(strategy) -> bool:
    """True for a published renderer's estimator (`Strategy.biased_by_construction`); False for the
    talk's strategies and for names that are not a strategy (``volpath``)."""
    try:
        return Strategy.parse(str(strategy)).biased_by_construction
    except InputError:
        return False


def peers_section(ctx: ReportContext) -> Markup:
    """The peers beside the talk's strategies, in the grids that hold a peer."""
    peers = {}
    for g in ctx.groups:
        rows = [r for r in g.rows if is_peer(r["strategy"]) or r["strategy"] in TALK_STRATEGIES]
        if any(is_peer(r["strategy"]) for r in rows):
            peers[g.key[:2]] = rows
    return peers_table(peers) if peers else missing("Not in this run (no pbrt, Cycles or appleseed strategies).")


def failed_section(ctx: ReportContext) -> Markup | None:
    """The failed jobs with their errors; no section when none failed."""
    failed = ctx.results[ctx.results["status"] != "ok"]
    return render("failed.html", jobs=[r for _, r in failed.iterrows()]) if len(failed) else None


# The page's sections in order: (anchor, title, builder). A builder takes the `ReportContext` and
# returns the section's HTML (`reports.html.templates.render`), or None to leave the section out;
# ``{run[suite]}`` in a title is the run's suite. Adding a section is one line here.
SECTIONS = [
    ("figure1", "Figure 1 of the talk, from this run", figure1_section),
    ("claims", "Claims of the talk", claims_report),
    ("glance", "At a glance", glance_section),
    ("cycles", "Blender Cycles against its own profile", cycles_section),
    ("grids", "Comparison grids", grids_section),
    ("tables", "Metrics per scene × strategy", tables_section),
    ("speed", "Speed against error", speed_against_error),
    ("calibration", "Calibration", lambda ctx: calibration_section(ctx.results)),
    ("noise", "Where the noise comes from", lambda ctx: noise_section(ctx.results)),
    ("fit", "Profile fit and model error", fit_section),
    ("regressions", "Regressions", lambda ctx: regressions_section(ctx.comparison, ctx.baseline_id)),
    ("stability", "Stability: the hard cases", stability_section),
    ("peers", "Peer strategies", peers_section),
    ("benchmarks", "Performance", performance),
    ("history", "History of suite {run[suite]}", lambda ctx: history_section(ctx.history, ctx.subjects)),
    ("failed", "Failed jobs", failed_section),
]


def report_context(store: Store, run_id: str, baseline: str | None, benchmarks_dir, fit_files,
                   alpha: float, perf_rule: Rule = Rule()) -> ReportContext:
    """Read the run, its baseline and its suite's history from ``store`` (the comparison with the
    baseline is one of `build_page`'s parts)."""
    run = store.run(run_id)
    results = normalise(store.results(run_id))
    baseline_id = resolve_baseline(store, run, baseline)
    if baseline_id is not None:
        store.run(baseline_id, field="--baseline")
    baseline_results = normalise(store.results(baseline_id)) if baseline_id is not None else None
    bench_files = load_benchmark_files(benchmarks_dir) if benchmarks_dir else []
    history = [(r, normalise(store.results(r["run_id"]))) for r in reversed(store.runs(run["suite"])[:HISTORY_RUNS])]
    return ReportContext(
        run=run, results=results,
        groups=[Group(i, key, jobs, select_rows(jobs)) for i, (key, jobs) in enumerate(groups(results))],
        baseline_id=baseline_id, baseline_results=baseline_results, comparison=None,
        bench_files=bench_files, history=history,
        subjects=commit_subjects([run.get("git_commit")] + [r.get("git_commit") for r, _ in history]),
        fit_files=fit_files, store_root=store.root, alpha=alpha, perf_rule=perf_rule)


# `build_page`'s parts, started longest first (cProfile of the 934-job nightly: speed 17 s, the
# comparison 15 s, claims 7 s, grids 5 s, the rest 6 s); the regressions section waits for the comparison.
COMPARISON = "comparison"
LONGEST_FIRST = ("speed", COMPARISON, "claims", "grids")
REPORT_PROCESSES = 2
PARALLEL_FROM_JOBS = 300  # smaller runs are reported in this process (a spawned one imports for ~2 s)


def _part(ctx: ReportContext, name: str):
    """One part of the page: the comparison, or a section's body and the data scripts it wrote."""
    if name == COMPARISON:
        return compare(ctx)
    own = dataclasses.replace(ctx, scripts={})
    body = next(build for anchor, _, build in SECTIONS if anchor == name)(own)
    return body, own.scripts


def build_page(ctx: ReportContext, processes: int = REPORT_PROCESSES) -> str:
    """The page's HTML from every section of `SECTIONS` (their data scripts land in ``ctx.scripts``)
    and ``ctx.comparison``, the parts built by up to ``processes`` spawned processes
    (`reports.processes.map_in_processes`); the page is the same whatever their number."""
    later = ("regressions",)
    names = list(LONGEST_FIRST) + [a for a, _, _ in SECTIONS if a not in LONGEST_FIRST + later]
    built = dict(zip(names, map_in_processes(_part, ctx, names, processes)))
    ctx.comparison = built.pop(COMPARISON)
    built.update({name: _part(ctx, name) for name in later})
    ctx.scripts = {"data/colour-maps.js": colour_maps_js()}
    sections = []
    for anchor, title, _ in SECTIONS:
        body, scripts = built[anchor]
        ctx.scripts.update(scripts)
        if body is not None:
            sections.append((anchor, title.format(run=ctx.run), body))
    return render("page.html", run=ctx.run, sections=sections, scripts=[n for n in ctx.scripts if n.endswith(".js")],
                  banner=banner(ctx.comparison, ctx.baseline_id), header=header(ctx),
                  written=datetime.now(timezone.utc).isoformat(timespec="seconds"))


def write_site(store_path, run_id: str, out_dir, baseline: str | None = None, benchmarks_dir=".benchmarks",
               fit_files=None, alpha: float = 0.01, perf_rule: Rule = Rule()) -> tuple[Path, Comparison | None]:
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
    perf_rule : reports.perf_history.Rule
        How the benchmark sessions' timings are judged (the performance section).
    """
    out = check_report_dir(out_dir, store_path)
    store = Store(store_path, create=False)
    try:
        run_id = resolve_run(store, run_id)
        if fit_files is None:
            fit_files = default_fit_files(store.root)
        ctx = report_context(store, run_id, baseline, benchmarks_dir, fit_files, alpha, perf_rule)
    finally:
        store.close()
    html = build_page(ctx, min(REPORT_PROCESSES, cpu_count()) if len(ctx.results) >= PARALLEL_FROM_JOBS else 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        os.chmod(tmp, 0o777 & ~current_umask())
        (tmp / REPORT_MARKER).write_text("written by bssrdf-bench report; the folder is replaced on the next report\n")
        (tmp / "static").mkdir()
        (tmp / "data").mkdir()
        for name in ("report.js", "report.css"):
            shutil.copyfile(STATIC / name, tmp / "static" / name)
        for cmap in COLOUR_MAPS:
            (tmp / "static" / f"cbar-{cmap}.png").write_bytes(colour_bar_png(cmap))
        for name, text in ctx.scripts.items():  # scripts, and the pictures of a section (bytes)
            if isinstance(text, bytes):
                (tmp / name).write_bytes(text)
            else:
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
    return out / "index.html", ctx.comparison


REPORT_MARKER = ".bssrdf-report"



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
