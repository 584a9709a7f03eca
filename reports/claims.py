"""The talk's claims, each tested on a run's own jobs (docs/claims.md).

King, Kulla, Conty, Fajardo, "BSSRDF Importance Sampling", SIGGRAPH 2013 talk.
Every ``claim_*`` function takes a run's results (`suites.store.Store.results`,
one row per job) and a loader of a row's images (`reports.images.JobImages`),
and returns a `Verdict`: what was measured, the numbers with their
uncertainty, and one of `HOLDS`, `CONDITION`, `FAILS`; `UNDECIDED` when the
interval straddles the claim's threshold (timings under load), `NOT_MEASURED`
when the jobs the claim needs are not in the run. Nothing here is typed in: change
the run and the verdicts follow.

Uncertainty: a ratio of mean variances carries the ratio estimator's 95% normal
interval over the pixel-channels it pairs (the pixels are independent
estimates); a ratio of quantiles of the relative variance (p99, median) a 95%
percentile bootstrap interval; a timing trend over a sweep the 95% interval of
its Theil-Sen slope. The intervals' measured rates: tests/test_claims.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from bssrdf_api.errors import InputError
from bssrdf_api.rng import rng_for
from bssrdf_api.scene import Sphere, load_scene
from reference.lobes import GAUSSIAN_RM_FACTOR, GaussianLobe
from reference.profile import parse_profile
from reference.strategy import POINT_CLOUD
from metrics.uniformity import lit_channels, relative_variance
from reports import point_cloud_rows
from suites.store import RUN_ALPHA

HOLDS, CONDITION, FAILS = "holds", "holds with a condition", "does not hold here"
UNDECIDED, NOT_MEASURED = "undecided here", "not measured in this run"  # interval too wide; jobs missing
ERROR = "not computed"  # the claim's inputs could not be read (the row says why)

ROUNDING_RELVAR = 1e-20     # a per-sample relative spread below 1e-10: zero to rounding (any real noise is >> 1e-6)
BOOTSTRAP_DRAWS = 400
LEVEL = 0.95
WEIGHT_MIS_SPEED_TOLERANCE = 1.10  # "does not affect the overall speed": at most 10% slower (issue 15's target)
RAY_SHARE_DOMINANT = 0.5           # "dominated by the cost of tracing the probe rays": more than half the time
TRUNCATION_TOLERANCE = 0.01        # a truncation losing more than 1% of the image is not "accurate"
UNTRUNCATED_RM_K = 40.0            # rm_k >= 40 loses <= exp(-20) = 2e-9: the untruncated profile
TIGHT_V = 1e-4                     # a sweep is "tight" when it reaches v <= 1e-4 mm^2
TIGHT_REFERENCE_V = 0.01           # ... and is compared with the default v = 0.01 mm^2
TIGHT_PENALTY = 1.25               # "without penalty": time and relative variance within 25% of v = 0.01
TALK_AXES = ("mis-uniform", "mis-pbrt")


@dataclass(frozen=True)
class Evidence:
    """What a claim's plot shows (`reports.html.claims.evidence_plot`): one point per job pair, job or
    sweep, ``(label, value, low, high)`` (low = high = value where there is no interval), against the
    claim's ``threshold``; ``better`` says which side of it the claim wants ("below" or "above")."""

    quantity: str               # the x axis' title
    points: tuple               # ((label, value, low, high), ...)
    threshold: float | None = None
    better: str = "below"
    log: bool = True


@dataclass(frozen=True)
class Verdict:
    """One row of the claims table."""

    claim: str                  # short name
    quote: str                  # the talk's words
    measurement: str            # what was measured, on which jobs
    verdict: str                # HOLDS | CONDITION | FAILS | UNDECIDED | NOT_MEASURED | ERROR
    numbers: str                # the numbers and their uncertainty
    jobs: tuple = ()            # job keys that show it (the report links their grids)
    curves: dict = field(default_factory=dict)  # plot data for the report, {title: [series]}
    evidence: Evidence | None = None  # the points of the claim's plot
    summary: str = ""           # one sentence; the report falls back to the first clause of ``numbers``


def _not_measured(claim, quote, measurement, why) -> Verdict:
    return Verdict(claim, quote, measurement, NOT_MEASURED, why)


# --- the pieces --------------------------------------------------------------------------------

def parts(strategy) -> tuple[str, str, str] | None:
    """(axis, lobe, hits) of a SPEC §3 strategy name, None for the baseline and the peers."""
    bits = str(strategy).split("/")
    return tuple(bits) if len(bits) == 3 else None


def one_gaussian(spec) -> GaussianLobe | None:
    """The lobe of a one-Gaussian profile, else None (also for a profile that cannot be read)."""
    try:
        lobes = parse_profile(str(spec)).lobes
    except (InputError, OSError):
        return None
    return lobes[0] if len(lobes) == 1 and isinstance(lobes[0], GaussianLobe) else None


def lobe_count(spec) -> int | None:
    try:
        return len(parse_profile(str(spec)).lobes)
    except (InputError, OSError):
        return None


def curved(scene) -> bool | None:
    """Whether the scene's object is curved (a sphere); None when the scene cannot be loaded."""
    try:
        return isinstance(load_scene(str(scene)).object, Sphere)
    except (InputError, OSError):
        return None


def ok_jobs(results):
    return results[results["status"] == "ok"] if len(results) else results


def job_seconds(row) -> float:
    """A job's CPU seconds (`metrics.timing`) where its implementation reports them, else its wall seconds."""
    cpu = row.get("cpu_seconds", math.nan)
    return float(cpu) if cpu is not None and np.isfinite(cpu) and cpu > 0 else float(row["seconds"])


def time_per_sample(row, img) -> float:
    """Seconds per pixel-sample of a job: `job_seconds` over spp × the pixels it renders."""
    n = int(np.count_nonzero(img.mask))
    return job_seconds(row) / (int(row["spp"]) * n) if n else math.nan


def bootstrap_ratio(a: np.ndarray, b: np.ndarray, stat=None, draws: int = BOOTSTRAP_DRAWS,
                    seed: int = 0, paired: bool = True) -> tuple[float, float, float]:
    """``stat(a) / stat(b)`` and its percentile bootstrap interval (level `LEVEL`).

    Parameters
    ----------
    a, b : (n,) and (m,) arrays
        Paired values (the same pixel-channels of two jobs; n = m), or two independent samples.
    stat : callable
        A statistic of a (draws, n) array along axis 1: `p99` (default) or `median`.
    paired : bool
        Resample the pixel-channels of both together (True) or each sample on its own.
    """
    stat = stat or p99
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.size == 0 or b.size == 0 or (paired and a.size != b.size):
        return math.nan, math.nan, math.nan
    rng = rng_for(seed, "bootstrap", a.size, b.size)
    ia = rng.integers(0, a.size, (draws, a.size))
    ib = ia if paired else rng.integers(0, b.size, (draws, b.size))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = float(stat(a[None], axis=1)[0] / stat(b[None], axis=1)[0])
        boot = stat(a[ia], axis=1) / stat(b[ib], axis=1)
    if not np.isfinite(boot).any():
        return ratio, math.nan, math.nan
    lo, hi = np.nanpercentile(boot, [50 * (1 - LEVEL), 50 * (1 + LEVEL)])
    return ratio, float(lo), float(hi)


def mean_ratio(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """``mean(a) / mean(b)`` of paired samples with its normal interval (level `LEVEL`) from the ratio
    estimator's standard error ``sd(a - R b) / (sqrt(n) mean(b))`` (Cochran 1977, §6.3)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.size < 2 or not b.mean() > 0:
        return math.nan, math.nan, math.nan
    ratio = float(a.mean() / b.mean())
    half = stats.norm.ppf(0.5 + LEVEL / 2) * float(np.std(a - ratio * b, ddof=1)) / (math.sqrt(a.size) * b.mean())
    return ratio, ratio - half, ratio + half


def nearest_rank(x, q: float, axis: int = -1):
    """The ``q`` quantile by nearest rank (the ceil(q n)-th smallest; Hyndman and Fan's type 1), by partition."""
    x = np.asarray(x)
    k = max(math.ceil(q * x.shape[axis]) - 1, 0)
    return np.take(np.partition(x, k, axis=axis), k, axis=axis)


def p99(x, axis):
    return nearest_rank(x, 0.99, axis)


def median(x, axis):
    return nearest_rank(x, 0.5, axis)


def trend_ratio(x, y, at: float, to: float) -> tuple[float, float, float]:
    """A robust line y(x) through the points (Theil-Sen, `scipy.stats.theilslopes`): y(to) / y(at),
    with the 95% interval of its slope. Robust, because single timings under load have outliers."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3 or np.ptp(x) == 0:
        return math.nan, math.nan, math.nan
    with np.errstate(invalid="ignore"):  # points on one line: scipy's interval formula takes sqrt(0 - eps)
        slope, intercept, low, high = stats.theilslopes(y, x, alpha=LEVEL)
    base = intercept + slope * at
    ends = sorted(max((base + s * (to - at)) / base, 0.0) for s in (low, high))  # a time is never negative
    return float((base + slope * (to - at)) / base), float(ends[0]), float(ends[1])


def paired_relvar(img_a, spp_a: int, img_b, spp_b: int) -> tuple[np.ndarray, np.ndarray]:
    """Relative variances of two jobs over the pixel-channels lit in both."""
    both = lit_channels(img_a.mean, img_a.mask) & lit_channels(img_b.mean, img_b.mask)
    return relative_variance(img_a.mean, img_a.var, spp_a)[both], relative_variance(img_b.mean, img_b.var, spp_b)[both]


def paired_var(img_a, img_b) -> tuple[np.ndarray, np.ndarray]:
    """Variances of the mean of two jobs over the pixel-channels both see."""
    both = np.broadcast_to((img_a.mask & img_b.mask)[..., None], img_a.var.shape)
    return np.asarray(img_a.var, dtype=np.float64)[both], np.asarray(img_b.var, dtype=np.float64)[both]


def lit_relvar(row, img) -> np.ndarray:
    return relative_variance(img.mean, img.var, int(row["spp"]))[lit_channels(img.mean, img.mask)]


def fmt_range(values, digits: int = 2) -> str:
    """``a–b`` (or one value) for a list of numbers."""
    v = [x for x in values if np.isfinite(x)]
    if not v:
        return "—"
    lo, hi = f"{min(v):.{digits}g}", f"{max(v):.{digits}g}"
    return lo if lo == hi else f"{lo}–{hi}"


def fmt_ci(value, lo, hi, digits: int = 3) -> str:
    return f"{value:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def with_resolution(results):
    """The ok jobs with their resolution as text (column ``res``), for matching."""
    jobs = ok_jobs(results).copy()
    jobs["res"] = [str(p.get("resolution")) if isinstance(p, dict) else "" for p in jobs["params"]]
    return jobs


def _with_parts(results, lobe=None, hits=None):
    """Ok SPEC §3 jobs with columns res, axis, lobe, hits (optionally one lobe mode, one hits mode)."""
    jobs = with_resolution(results)
    split = [parts(s) for s in jobs["strategy"]]
    jobs = jobs[np.array([p is not None for p in split], bool)].copy()
    split = [p for p in split if p is not None]
    for i, name in enumerate(("axis", "lobe", "hits")):
        jobs[name] = [p[i] for p in split]
    if lobe is not None:
        jobs = jobs[jobs["lobe"] == lobe]
    if hits is not None:
        jobs = jobs[jobs["hits"] == hits]
    return jobs


MATCH = ["scene", "profile", "impl", "spp", "seed", "res"]


def _pairs(results, key_columns, column, first, second):
    """Rows of ``results`` matched on ``key_columns`` where ``column`` is ``first`` and ``second``;
    of pairs that differ only in spp (a convergence series) only the one with the most spp."""
    a = results[results[column] == first]
    b = results[results[column] == second]
    merged = a.reset_index().merge(b.reset_index(), on=key_columns, suffixes=("_a", "_b"))
    if not len(merged):
        return []
    rest = [k for k in key_columns if k != "spp"]
    merged = merged[merged["spp"] == merged.groupby(rest, dropna=False)["spp"].transform("max")]
    return [(results.loc[m["index_a"]], results.loc[m["index_b"]]) for _, m in merged.iterrows()]


# --- the claims ---------------------------------------------------------------------------------

def claim_flat_perfect(results, images) -> Verdict:
    """Disk sampling of one lobe with axis normal on a plane: pdf_disk ∝ R, so f/p is the same for every sample."""
    name = "Perfect importance sampling on flat surfaces"
    quote = "For flat surfaces this results in perfect importance sampling."
    what = ("median relative variance var×spp/mean² over the lit pixels, scene plane, one-lobe profiles "
            f"(pdf ∝ profile), axis normal, all hits; zero to rounding: ≤ {ROUNDING_RELVAR:g}")
    jobs = _with_parts(results, hits="all")
    one_lobe = np.array([lobe_count(p) == 1 for p in jobs["profile"]], bool)
    jobs = jobs[(jobs["scene"] == "plane").to_numpy() & one_lobe]
    sel = jobs[jobs["axis"] == "normal"]
    if not len(sel):
        return _not_measured(name, quote, what, "No axis-normal job with a one-lobe profile on the plane.")
    lines, at_rounding, points = [], [], []
    for _, row in sel.iterrows():
        r = lit_relvar(row, images(row))
        med = float(np.median(r)) if r.size else math.nan
        at_rounding.append(med <= ROUNDING_RELVAR)
        points.append((f"{row['impl']} {row['profile']}", med, med, med))
        lines.append(f"{row['impl']} {row['strategy']} {row['profile']}: median {med:.2g}, "
                     f"{np.mean(r <= ROUNDING_RELVAR):.0%} of the lit pixel-channels at rounding level")
    scale = [(f"axis MIS: {row['impl']} {row['strategy'].split('/')[0]}",
              float(np.median(lit_relvar(row, images(row))))) for _, row in jobs[jobs["axis"] != "normal"].iterrows()]
    if scale:
        lines.append("for scale, axis MIS on the same plane: median " + fmt_range([m for _, m in scale]))
    points += [(label, m, m, m) for label, m in scale]
    verdict = HOLDS if all(at_rounding) else CONDITION if any(at_rounding) else FAILS
    evidence = Evidence("median relative variance on the plane", tuple(points), ROUNDING_RELVAR)
    summary = (f"Axis normal's median relative variance is at rounding level in {sum(at_rounding)} of "
               f"{len(at_rounding)} plane jobs.")
    return Verdict(name, quote, what, verdict, "; ".join(lines) + ". The other pixels lie within Rm of the shadow "
                   "step, where E(x) is not constant.", tuple(sel["job_key"]), evidence=evidence, summary=summary)


def claim_axis_mis_uniform(results, images) -> Verdict:
    """Axis MIS against axis normal: the tail of the relative variance on curved surfaces, its cost on flat ones."""
    name = "Axis MIS gives more uniform variance"
    quote = "[Axis MIS:] the denominator can never become small which ensures more uniform variance."
    what = ("median, p99 and maximum of the relative variance, and the mean variance, of axis mis-uniform and "
            "mis-pbrt against axis normal (same scene, profile, spp; weight MIS, all hits); curved: the sphere; "
            "95% intervals over pixels (bootstrap for p99)")
    jobs = _with_parts(results, lobe="mis", hits="all")
    pairs = [(axis, a, b) for axis in TALK_AXES for a, b in _pairs(jobs, MATCH, "axis", axis, "normal")]
    if not pairs:
        return _not_measured(name, quote, what, "No job pairs of axis normal and axis MIS.")
    rows, keys = [], []
    for axis, mis, normal in pairs:
        ra, rb = paired_relvar(images(mis), int(mis["spp"]), images(normal), int(normal["spp"]))
        va, vb = paired_var(images(normal), images(mis))
        rows.append({"axis": axis, "label": f"{mis['scene']} {mis['profile']} {mis['impl']} {axis}",
                     "curved": curved(mis["scene"]), "p99": bootstrap_ratio(ra, rb, p99),
                     "max": (rb.max(), ra.max()) if ra.size else (math.nan, math.nan),
                     "median": (np.median(rb), np.median(ra)) if ra.size else (math.nan, math.nan),
                     "cost": mean_ratio(va, vb)})  # mean variance of normal / of axis MIS
        keys += [mis["job_key"], normal["job_key"]]
    bent = [r for r in rows if r["curved"]]
    flat = [r for r in rows if r["curved"] is False]
    shrinks = [r for r in (bent or rows) if r["p99"][2] < 1]
    cheaper = [r for r in flat if r["cost"][2] < 1]
    verdict = FAILS if not shrinks else HOLDS if len(shrinks) == len(bent or rows) and not cheaper else CONDITION
    text = [f"curved: the p99 falls in {len(shrinks)} of {len(bent or rows)} pairs"]
    text += [f"{r['label']}: p99 ×{fmt_ci(*r['p99'], 2)}, max {r['max'][0]:.3g} → {r['max'][1]:.3g}, "
             f"median {r['median'][0]:.2g} → {r['median'][1]:.2g}" for r in bent]
    if flat:
        text.append(f"flat ({', '.join(sorted({r['label'].split()[0] for r in flat}))}): axis MIS raises the p99 "
                    f"×{fmt_range([r['p99'][0] for r in flat])}, and axis normal has the lower mean variance in "
                    f"{len(cheaper)} of {len(flat)} pairs: ×"
                    + ", ×".join(f"{fmt_range([r['cost'][0] for r in flat if r['axis'] == a])} of {a}'s"
                                 for a in TALK_AXES if any(r["axis"] == a for r in flat))
                    + " (two thirds, or half, of the probes of axis MIS run along the surface)")
    evidence = Evidence("p99 of relative variance, axis MIS / axis normal",
                        tuple((r["label"], *r["p99"]) for r in bent + flat), 1.0)
    summary = (f"On curved surfaces axis MIS lowers the tail of the relative variance in {len(shrinks)} of "
               f"{len(bent or rows)} pairs" + (f"; on flat ones axis normal is cheaper in {len(cheaper)} of "
                                              f"{len(flat)}." if flat else "."))
    return Verdict(name, quote, what, verdict, "; ".join(text), tuple(dict.fromkeys(keys)), evidence=evidence,
                   summary=summary)


def claim_arbitrary_geometry(results, images) -> Verdict:
    """The talk's strategies are unbiased on every scene; axis normal is biased where faces meet."""
    name = "Unbiased on arbitrary geometry"
    quote = ("A simple importance-sampling method for rendering subsurface light transport described by a BSSRDF "
             "on arbitrary geometry without any pre-computation. [abstract]")
    what = ("the run's bias test of every job against the exact value (bias_detected: Holm over the run's jobs, "
            "family-wise α = 1%) for the talk's axis MIS strategies, and for axis normal")
    jobs = _with_parts(results)
    tested = jobs[jobs["bias_detected"].notna()] if "bias_detected" in jobs else jobs.iloc[:0]
    talk = tested[tested["axis"].isin(TALK_AXES)]
    if not len(talk):
        return _not_measured(name, quote, what, "No axis MIS job compared with the exact value.")
    flagged = talk[talk["bias_detected"] > 0]
    normal = tested[tested["axis"] == "normal"]
    normal_flagged = normal[normal["bias_detected"] > 0]
    numbers = (f"axis MIS: {len(flagged)} of {len(talk)} jobs biased"
               + (f" ({', '.join(sorted(set(flagged['scene'] + ' ' + flagged['profile'])))})" if len(flagged) else "")
               + f" on {talk['scene'].nunique()} scenes; axis normal: {len(normal_flagged)} of {len(normal)} biased"
               + (f", on {', '.join(sorted(set(normal_flagged['scene'])))} (faces perpendicular to N, SPEC §3)"
                  if len(normal_flagged) else ""))
    points = tuple((f"{label} · {scene}", p, p, p) for label, jobs in (("axis MIS", talk), ("axis normal", normal))
                   for scene, p in jobs.groupby("scene")["bias_p_run"].min().items()) if "bias_p_run" in tested else ()
    evidence = Evidence("smallest run-level p-value of the bias test, per scene", points, RUN_ALPHA, "above")
    summary = (f"{len(flagged)} of {len(talk)} axis-MIS jobs are biased on {talk['scene'].nunique()} scenes; "
               f"axis normal {len(normal_flagged)} of {len(normal)}.")
    return Verdict(name, quote, what, FAILS if len(flagged) else HOLDS, numbers,
                   tuple(flagged["job_key"]) + tuple(normal_flagged["job_key"]), evidence=evidence, summary=summary)


def _keys(pairs) -> tuple:
    return tuple(row["job_key"] for pair in pairs for row in pair)


def _weight_pairs(results):
    """(single, mis) job pairs with a multi-lobe profile, and those with one lobe (the control)."""
    pairs = _pairs(_with_parts(results, hits="all"), MATCH + ["axis", "hits"], "lobe", "single", "mis")
    counts = [lobe_count(m["profile"]) or 0 for _, m in pairs]
    return [p for p, k in zip(pairs, counts) if k > 1], [p for p, k in zip(pairs, counts) if k == 1]


def claim_weight_mis_noise(results, images) -> Verdict:
    """Mean variance of lobe mode single over weight MIS: above 1 for multi-lobe profiles, 1 for one lobe."""
    name = "Weight MIS reduces the noise of complex profiles"
    quote = "[Weight MIS] significantly reduces the noise of complex profiles."
    what = ("mean variance of lobe mode single / weight MIS (same scene, profile, axis, spp; all hits), "
            "95% interval over pixels; one-lobe profiles as the control (1 by construction)")
    multi, single_lobe = _weight_pairs(results)
    if not multi:
        return _not_measured(name, quote, what, "No single-lobe / weight-MIS job pairs with a multi-lobe profile.")
    ratios = [mean_ratio(*paired_var(images(s), images(m))) for s, m in multi]
    control = [mean_ratio(*paired_var(images(s), images(m)))[0] for s, m in single_lobe]
    above = [r for r in ratios if r[1] > 1]
    verdict = HOLDS if len(above) == len(ratios) else CONDITION if above else FAILS
    examples = "; ".join(f"{s['scene']} {s['profile']} {s['strategy'].split('/')[0]} ×{fmt_ci(*r)}"
                         for (s, _), r in list(zip(multi, ratios))[:4])
    numbers = (f"multi-lobe: single has ×{fmt_range([r[0] for r in ratios], 3)} the variance of weight MIS "
               f"({len(above)} of {len(ratios)} intervals above 1; {examples})"
               + (f"; one lobe: ×{fmt_range(control, 3)}" if control else ""))
    evidence = Evidence("mean variance, single lobe / weight MIS",
                        tuple((f"{s['scene']} {s['profile']} {s['impl']} {s['strategy'].split('/')[0]}", *r)
                              for (s, _), r in zip(multi, ratios)), 1.0, "above")
    summary = (f"Without weight MIS the variance is ×{fmt_range([r[0] for r in ratios], 3)} ({len(above)} of "
               f"{len(ratios)} pairs above 1).")
    return Verdict(name, quote, what, verdict, numbers, _keys(multi), evidence=evidence, summary=summary)


def job_ray_shares(results) -> dict[str, float]:
    """Median ``ray_time_share`` (`metrics.timing`) of the run's jobs per scene; {} where no job has one."""
    if "ray_time_share" not in results:
        return {}
    jobs = ok_jobs(results)
    jobs = jobs[np.isfinite(jobs["ray_time_share"].astype(float))]
    return {str(k): float(v) for k, v in jobs.groupby("scene")["ray_time_share"].median().items()}


def ray_shares(benchmarks) -> dict[str, float]:
    """``ray_time_share`` of every benchmark in the newest benchmark file that records one."""
    for _, doc in reversed(list(benchmarks)):
        found = {b.get("name", "?"): float(b["extra_info"]["ray_time_share"]) for b in doc.get("benchmarks", [])
                 if isinstance(b.get("extra_info"), dict) and "ray_time_share" in b["extra_info"]}
        if found:
            return found
    return {}


def claim_weight_mis_speed(results, images, benchmarks=None) -> Verdict:
    """Seconds of weight MIS over single lobe on multi-lobe profiles; the ray share from the benchmarks."""
    name = "Weight MIS costs no speed"
    quote = ("The increased complexity of the weight calculation does not affect the overall speed "
             "[because it is] dominated by the cost of tracing the probe rays.")
    what = ("job time of weight MIS / lobe mode single on multi-lobe profiles (same scene, axis, spp; all hits): "
            f"geometric mean with a 95% t interval over the pairs, against ×{WEIGHT_MIS_SPEED_TOLERANCE}; "
            "ray share of the CPU time (ray_time_share: the run's jobs, median per scene, else the benchmarks)")
    multi, _ = _weight_pairs(results)
    if not multi:
        return _not_measured(name, quote, what, "No single-lobe / weight-MIS job pairs with a multi-lobe profile.")
    logs = np.log([job_seconds(m) / job_seconds(s) for s, m in multi])
    mean = float(np.exp(logs.mean()))
    clock = "CPU time" if all(job_seconds(r) != float(r["seconds"]) for pair in multi for r in pair) \
        else "wall-clock time, under the machine's load"
    lo = hi = math.nan
    if len(logs) > 1:
        half = stats.t.ppf(0.5 + LEVEL / 2, len(logs) - 1) * logs.std(ddof=1) / math.sqrt(len(logs))
        lo, hi = float(np.exp(logs.mean() - half)), float(np.exp(logs.mean() + half))
    verdict = HOLDS if hi <= WEIGHT_MIS_SPEED_TOLERANCE else FAILS if lo > WEIGHT_MIS_SPEED_TOLERANCE else UNDECIDED
    numbers = (f"weight MIS takes ×{fmt_ci(mean, lo, hi)} the time of single lobe (range "
               f"{fmt_range(np.exp(logs), 3)}, {len(logs)} pairs; {clock})")
    shares = job_ray_shares(results) or ray_shares(benchmarks or [])
    if shares:
        dominated = all(v > RAY_SHARE_DOMINANT for v in shares.values())
        numbers += (f". The reason given, probe rays dominating the time, {HOLDS if dominated else FAILS}: "
                    "ray share " + ", ".join(f"{k} {v:.2f}" for k, v in shares.items()))
        if not dominated and verdict == HOLDS:
            verdict = CONDITION
    else:
        numbers += ". The reason given (the ray share) is not measured in this run: no job or benchmark records it"
    points = ((f"geometric mean of {len(logs)}", mean, lo, hi),) + tuple(
        (f"{s['scene']} {s['profile']} {s['strategy'].split('/')[0]}", *(float(np.exp(x)),) * 3)
        for (s, _), x in zip(multi, logs))
    evidence = Evidence("job time, weight MIS / single lobe", points, WEIGHT_MIS_SPEED_TOLERANCE, log=False)
    summary = f"Weight MIS takes ×{fmt_ci(mean, lo, hi)} the time of single-lobe sampling ({clock})."
    return Verdict(name, quote, what, verdict, numbers, _keys(multi[:4]), evidence=evidence, summary=summary)


def truncation_sweep(results, images) -> dict[tuple, list[dict]]:
    """Per (scene, impl, strategy, resolution, spp, v): every rm_k of a sweep with its bias and time per sample.

    The truncation bias is exact: the image sum of the exact value at rm_k over that of the
    untruncated reference (the sweep's rm_k >= `UNTRUNCATED_RM_K`), minus 1. ``mc_bias`` is the
    job's own estimate against the same reference, with its 95% interval.
    """
    jobs = with_resolution(results)
    out = {}
    for _, row in jobs.iterrows():
        lobe = one_gaussian(row["profile"])
        if lobe is not None and isinstance(row.get("exact_path"), str) and row["exact_path"]:
            key = (row["scene"], row["impl"], row["strategy"], row["res"], int(row["spp"]), lobe.v)
            out.setdefault(key, []).append((lobe.rm_k, row))
    sweeps = {}
    for key, members in out.items():
        ks = sorted({k for k, _ in members})
        if len(ks) < 3 or ks[-1] < UNTRUNCATED_RM_K:
            continue
        ref_img = images(next(r for k, r in members if k == ks[-1]))
        points = []
        for k, row in sorted(members, key=lambda m: (m[0], m[1]["seed"])):
            if k == ks[-1]:
                continue
            img = images(row)
            seen = np.broadcast_to((img.mask & ref_img.mask)[..., None], img.mean.shape)
            total = float(ref_img.ref[seen].sum())
            mc = float(img.mean[seen].sum()) / total - 1.0
            half = stats.norm.ppf(0.5 + LEVEL / 2) * math.sqrt(float(img.var[seen].sum())) / total
            points.append({"rm_k": k, "bias": float(img.ref[seen].sum()) / total - 1.0, "mc_bias": mc,
                           "mc_low": mc - half, "mc_high": mc + half,
                           "time_per_sample": time_per_sample(row, img), "job_key": row["job_key"]})
        sweeps[key] = points
    return sweeps


def claim_truncation(results, images) -> Verdict:
    """Rm = sqrt(12.46 v): the truncation's bias against the time per sample, over rm_k."""
    name = "Rm = √(12.46 v) balances accuracy and speed"
    quote = "Rm = √(12.46 v) [is] a reasonable compromise between accuracy and speed."
    what = ("a sweep of the truncation multiplier (profile gaussian:v=V,rm_k=K): the exact bias of the truncated "
            "image against the untruncated one (rm_k = 40), and the time per sample with a robust trend over rm_k "
            f"(Theil-Sen, 95% interval); accurate: |bias| ≤ {TRUNCATION_TOLERANCE:.0%}; a trade-off: a larger "
            "rm_k costs time")
    sweeps = truncation_sweep(results, images)
    lines, accurate, costly, keys, series, evidence_points = [], [], [], [], [], []
    for (scene, impl, strategy, _, _, v), points in sweeps.items():
        at = [p for p in points if math.isclose(p["rm_k"], GAUSSIAN_RM_FACTOR)]
        if not at:
            continue
        top, low = max(p["rm_k"] for p in points), min(points, key=lambda p: p["rm_k"])
        ratio = trend_ratio([p["rm_k"] for p in points], [p["time_per_sample"] for p in points],
                            GAUSSIAN_RM_FACTOR, top)
        accurate.append(abs(at[0]["bias"]) <= TRUNCATION_TOLERANCE)
        costly.append((scene, ratio[1] > 1))
        lines.append(f"{scene} {impl} v={v:g}: bias {at[0]['bias']:+.3%} at 12.46 (its estimate "
                     f"{at[0]['mc_bias']:+.3%} [{at[0]['mc_low']:+.3%}, {at[0]['mc_high']:+.3%}]), "
                     f"{low['bias']:+.2%} at rm_k {low['rm_k']:g}; time per sample at rm_k {top:g} "
                     f"×{fmt_ci(*ratio)} of 12.46's")
        keys += [p["job_key"] for p in points]
        series.append({"label": f"{scene} · {impl} · v={v:g}", "points": points})
        evidence_points.append((f"{scene} · {impl} · v={v:g}", *(max(abs(at[0]["bias"]), 1e-12),) * 3))
    if not lines:
        return _not_measured(name, quote, what, "No rm_k sweep (three or more rm_k, 12.46 and one ≥ 40, "
                                                "compared with the exact value).")
    free = sorted({scene for scene, cost in costly if not cost})
    verdict = FAILS if not all(accurate) else CONDITION if free else HOLDS
    note = (f" On {', '.join(free)} a larger Rm costs no measurable time (the interval's lower end is not above 1): "
            "there the truncation's bias buys nothing." if free else "")
    evidence = Evidence("|truncation bias| at rm_k = 12.46 (relative)", tuple(evidence_points), TRUNCATION_TOLERANCE)
    summary = (f"The truncation at 12.46 changes the image by {fmt_range([100 * p[1] for p in evidence_points])}%"
               + (f"; on {', '.join(free)} a larger Rm costs no time." if free else "; a larger Rm costs time."))
    return Verdict(name, quote, what, verdict, "; ".join(lines) + "." + note, tuple(keys), {"truncation": series},
                   evidence=evidence, summary=summary)


def tight_sweep(results, images) -> dict[tuple, list[dict]]:
    """Per (scene, impl, strategy, resolution, spp): every v of a one-Gaussian sweep (default rm_k) of disk
    sampling (the point cloud's sweeps over its spacing are its own rows' data)."""
    out = {}
    for _, row in with_resolution(results).iterrows():
        if row["strategy"] == POINT_CLOUD:
            continue
        lobe = one_gaussian(row["profile"])
        if lobe is not None and lobe.rm_k == GAUSSIAN_RM_FACTOR:
            key = (row["scene"], row["impl"], row["strategy"], row["res"], int(row["spp"]))
            out.setdefault(key, []).append((lobe.v, row))
    sweeps = {}
    for key, members in out.items():
        vs = sorted({v for v, _ in members})
        if len(vs) < 3 or vs[0] > TIGHT_V or not any(math.isclose(v, TIGHT_REFERENCE_V) for v in vs):
            continue
        points = []
        for v, row in sorted(members, key=lambda m: (m[0], m[1]["seed"])):
            img = images(row)
            r = lit_relvar(row, img)
            points.append({"v": v, "time_per_sample": time_per_sample(row, img), "relvar": r,
                           "relvar_median": float(np.median(r)) if r.size else math.nan,
                           "biased": bool(row.get("bias_detected", 0) == 1), "job_key": row["job_key"]})
        sweeps[key] = points
    return sweeps


def claim_tight_kernels(results, images) -> Verdict:
    """Time per sample and relative variance against v: no penalty as v falls from 0.01 to the smallest."""
    name = "Tight kernels without penalty"
    quote = "Tight diffusion kernels can be used without penalty."
    what = (f"a sweep of one Gaussian's v (down to ≤ {TIGHT_V:g} mm²): at the smallest v against v = 0.01, the "
            "time per sample (robust trend over log v, 95% interval) and the median relative variance (bootstrap "
            f"95% interval), and the bias test at every v; no penalty: both at most ×{TIGHT_PENALTY}")
    sweeps = tight_sweep(results, images)
    if not sweeps:
        return _not_measured(name, quote, what, f"No sweep of v down to {TIGHT_V:g} with v = 0.01 in it.")
    lines, outcomes, keys, series, evidence_points = [], [], [], [], []
    for (scene, impl, strategy, _, _), points in sweeps.items():
        smallest = min(points, key=lambda p: p["v"])
        ref = next(p for p in points if math.isclose(p["v"], TIGHT_REFERENCE_V))
        t = trend_ratio(np.log10([p["v"] for p in points]), [p["time_per_sample"] for p in points],
                        math.log10(TIGHT_REFERENCE_V), math.log10(smallest["v"]))
        r = bootstrap_ratio(smallest["relvar"], ref["relvar"], median, paired=False)
        biased = [p["v"] for p in points if p["biased"]]
        if biased or t[1] > TIGHT_PENALTY or r[1] > TIGHT_PENALTY:
            outcomes.append(FAILS)
        elif t[2] <= TIGHT_PENALTY and r[2] <= TIGHT_PENALTY:
            outcomes.append(HOLDS)
        else:
            outcomes.append(UNDECIDED)
        evidence_points += [(f"{scene} {impl}: time per sample", *t), (f"{scene} {impl}: median relvar", *r)]
        lines.append(f"{scene} {impl}: at v = {smallest['v']:g} the time per sample is ×{fmt_ci(*t)} and the median "
                     f"relative variance ×{fmt_ci(*r)} of v = 0.01's"
                     + (f"; bias detected at v = {', '.join(f'{v:g}' for v in biased)}" if biased else ""))
        keys += [p["job_key"] for p in points]
        series.append({"label": f"{scene} · {impl}", "points": points})
    # some hold and some not: a condition (which, the numbers say); a penalty but no hold: fails;
    # no penalty found but some intervals too wide: undecided
    verdict = ((CONDITION if HOLDS in outcomes else FAILS) if FAILS in outcomes
               else HOLDS if set(outcomes) == {HOLDS} else UNDECIDED)
    evidence = Evidence(f"at the smallest v / at v = {TIGHT_REFERENCE_V:g}", tuple(evidence_points), TIGHT_PENALTY)
    summary = (f"At the smallest v the time per sample and the median relative variance are ×"
               f"{fmt_range([p[1] for p in evidence_points])} of v = {TIGHT_REFERENCE_V:g}'s.")
    return Verdict(name, quote, what, verdict, "; ".join(lines) + ".", tuple(keys), {"tight": series},
                   evidence=evidence, summary=summary)


# --- the comparison with point clouds (reports/point_cloud_rows.py, docs/point-clouds.md) ---------

POINT_CLOUD_GROWTH = 10.0   # "an overhead": the point cloud's bytes at the disk's error grow ×10 over the sweep
SPACING_CLOSE = 3.0         # "must ensure a minimum spacing close to the mean free path": s(1%) at most ×3 the
                            # kernel's width √v (finer still: the claim holds the more)


def _bytes(x) -> str:
    if not np.isfinite(x):
        return "—"
    return next(f"{x / 2**k:.3g} {unit}" for k, unit in ((30, "GiB"), (20, "MiB"), (10, "KiB"), (0, "bytes"))
                if x >= 2**k or k == 0)


def _ratio_hint(data, scene, error) -> float:
    """The median s/√v at which the point cloud reaches ``error`` on ``scene`` where it was measured: the
    estimate for a v whose every spacing was refused for memory."""
    found = [hit["spacing"] / math.sqrt(v) for (sc, v, _), e in data.items() if sc == scene
             for hit in [point_cloud_rows.at_error(e["points"], error)] if hit is not None]
    return float(np.median(found)) if found else math.nan


def claim_point_cloud_memory(results, images) -> Verdict:
    """The point cloud's bytes at the disk method's error, over v; the disk method keeps none per scene."""
    name = "Disk sampling has no memory overhead"
    quote = "[Disk sampling] has no memory overhead [against] a much more complicated implementation based around point clouds."
    what = ("per scene and v: the disk method's relative RMS error against the exact image at its spp, and the bytes of the "
            "point set (implementation point-cloud, exact sum) at the spacing that reaches that error (log-log "
            "between the bracketing spacings), with the point cloud's time there against the disk job's; the disk "
            f"method stores nothing per scene; an overhead: the point cloud's bytes grow ×{POINT_CLOUD_GROWTH:g} or "
            "pass the memory limit as v falls")
    data = point_cloud_rows.sweeps(results, images)
    lines, keys, per_scene = [], [], {}
    for (scene, v, _), entry in sorted(data.items()):
        disk = point_cloud_rows.disk_job(entry)
        if disk is None:
            continue
        need = point_cloud_rows.needed(entry, disk["error"], v, _ratio_hint(data, scene, disk["error"]))
        per_scene.setdefault(scene, []).append((v, need))
        timing = (f", {need['seconds']:.3g} s against the disk's {disk['seconds']:.3g} s"
                  if need["reached"] and np.isfinite(need["seconds"]) else "")
        lines.append(f"{scene} v={v:g}: disk error {disk['error']:.2%} at {disk['spp']} spp; the point cloud needs "
                     f"s = {need['spacing']:.3g} mm, {need['point_count']:,.0f} points, {_bytes(need['point_bytes'])}"
                     + ("" if need["reached"] else " (estimated: beyond the finest spacing that ran)")
                     + (" (at most: the coarsest spacing measured reaches it)" if need["coarsest"] else "") + timing)
        keys += [disk["job_key"]] + [p["job_key"] for p in entry["points"]]
    if not lines:
        return _not_measured(name, quote, what, "No point-cloud sweep beside a disk-sampling job of the same scene and v.")
    grows = []
    for scene, items in per_scene.items():
        items = sorted(items, key=lambda t: t[0])
        smallest, largest = items[0][1], items[-1][1]
        grows.append(not smallest["coarsest"] and (not smallest["reached"] or np.isfinite(smallest["point_bytes"])
                     and smallest["point_bytes"] >= POINT_CLOUD_GROWTH * largest["point_bytes"]))
    verdict = HOLDS if all(grows) else CONDITION
    meshes = {}
    for (scene, v, _), entry in data.items():
        meshes.setdefault(scene, set()).update(int(d["triangles"]) for d in entry["disk"] if np.isfinite(d["triangles"]))
    scene_note = "".join(f"; its {scene} on Embree: {fmt_range(sorted(n), 7)} triangles over the sweep"
                         for scene, n in sorted(meshes.items()) if n)
    points = tuple((f"{scene} v={v:g}", need["point_bytes"], need["point_bytes"], need["point_bytes"])
                   for scene, items in sorted(per_scene.items()) for v, need in sorted(items, key=lambda t: t[0])
                   if np.isfinite(need["point_bytes"]))
    evidence = Evidence("bytes of the point set at the disk method's error (disk sampling: 0)", points)
    summary = (f"Disk sampling keeps 0 bytes per scene; the point cloud needs up to {_bytes(max(p[1] for p in points))} "
               "at the disk method's error." if points else "")
    return Verdict(name, quote, what, verdict, f"disk sampling: 0 bytes per scene beyond the scene{scene_note}. "
                   + "; ".join(lines) + ".", tuple(keys), evidence=evidence, summary=summary)


def claim_point_cloud_spacing(results, images) -> Verdict:
    """The spacing the point cloud needs for 1% error at each v, against the disk method's time to 1%."""
    name = "Tight kernels cost point clouds, not disk sampling"
    quote = ("Tight diffusion kernels can be used without penalty, while point cloud based methods must ensure a "
             "minimum spacing close to the mean-free path or suffer loss of detail.")
    what = (f"per scene and v: the spacing s at which the point cloud (exact sum) reaches {point_cloud_rows.TARGET_ERROR:.0%} "
            "relative RMS error against the exact image (log-log between the bracketing spacings), as s/√v (√v: the "
            "Gaussian's width, the mean free path's role), its points and bytes; the disk method's time to the same "
            f"error, time × (error / 1%)², at the smallest v against v = {TIGHT_REFERENCE_V:g}; holds when that time "
            f"is within ×{TIGHT_PENALTY} (the trend's interval) and s/√v ≤ {SPACING_CLOSE:g} at every v")
    data = point_cloud_rows.sweeps(results, images)
    by_scene: dict = {}
    for (scene, v, _), entry in sorted(data.items()):
        by_scene.setdefault(scene, []).append((v, entry))
    lines, outcomes, keys, points = [], [], [], []
    target = point_cloud_rows.TARGET_ERROR
    for scene, items in by_scene.items():
        hint = _ratio_hint(data, scene, target)
        needs = [(v, point_cloud_rows.needed(e, target, v, hint), e) for v, e in items]
        ratios = [n["spacing"] / math.sqrt(v) for v, n, _ in needs if np.isfinite(n["spacing"]) and not n["coarsest"]]
        bounds = [n["spacing"] / math.sqrt(v) for v, n, _ in needs if n["coarsest"]]  # s(1%)/√v at least this
        close = bool(ratios) and all(r <= SPACING_CLOSE for r in ratios) and all(b <= SPACING_CLOSE for b in bounds)
        unsure = close and bool(bounds)  # the sweep stops short of the spacing 1% needs somewhere
        disk = {v: d for v, d in ((v, point_cloud_rows.disk_job(e)) for v, e in items) if d is not None}
        penalty = (math.nan,) * 3
        if len(disk) >= 3 and min(disk) <= TIGHT_V and any(math.isclose(v, TIGHT_REFERENCE_V) for v in disk):
            vs = sorted(disk)  # a robust trend over log v: one job's time under load (a JIT warm-up) is an outlier
            penalty = trend_ratio(np.log10(vs), [point_cloud_rows.time_to_error(disk[v], target) for v in vs],
                                  math.log10(TIGHT_REFERENCE_V), math.log10(vs[0]))
        if not ratios or not np.isfinite(penalty[0]):
            outcomes.append(UNDECIDED)
        elif penalty[1] > TIGHT_PENALTY:
            outcomes.append(FAILS)
        elif penalty[2] > TIGHT_PENALTY or unsure:
            outcomes.append(UNDECIDED)
        else:
            outcomes.append(HOLDS if close else CONDITION)
        refused = [r for _, e in items for r in e["refused"]]
        points += [(f"{scene} v={v:g}", n["spacing"] / math.sqrt(v), n["spacing"] / math.sqrt(v), n["spacing"] / math.sqrt(v))
                   for v, n, _ in needs if np.isfinite(n["spacing"])]
        lines.append(f"{scene}: s(1%)/√v " + ", ".join(
            f"{n['spacing'] / math.sqrt(v):.2g} at v={v:g} ({n['point_count']:,.0f} points, {_bytes(n['point_bytes'])}"
            + ("" if n["reached"] else ", estimated: refused or beyond the sweep")
            + (", at least: the coarsest spacing measured" if n["coarsest"] else "") + ")" for v, n, _ in needs)
            + (f"; the disk method's time to 1% at v={min(disk):g} ×{fmt_ci(*penalty)} of v={TIGHT_REFERENCE_V:g}'s "
               "(Theil-Sen over log v)" if np.isfinite(penalty[0]) else "")
            + (f"; {len(refused)} point sets refused for memory, up to {max(r['point_count'] for r in refused):,} points "
               f"= {_bytes(max(r['point_bytes'] for r in refused))}" if refused else ""))
        keys += [p["job_key"] for _, e in items for p in e["points"]]
    if not lines:
        return _not_measured(name, quote, what, "No point-cloud sweep over the spacing.")
    verdict = (FAILS if FAILS in outcomes else UNDECIDED if UNDECIDED in outcomes
               else HOLDS if set(outcomes) == {HOLDS} else CONDITION)
    evidence = Evidence(f"spacing s/√v the point cloud needs for {target:.0%} error", tuple(points), SPACING_CLOSE)
    summary = (f"The point cloud needs a spacing of {fmt_range([p[1] for p in points])} √v for {target:.0%} error "
               f"(the claim: at most {SPACING_CLOSE:g} √v)." if points else "")
    return Verdict(name, quote, what, verdict, "; ".join(lines) + ".", tuple(keys), evidence=evidence, summary=summary)


CLAIMS = (claim_flat_perfect, claim_axis_mis_uniform, claim_arbitrary_geometry, claim_weight_mis_noise,
          claim_weight_mis_speed, claim_truncation, claim_tight_kernels, claim_point_cloud_memory,
          claim_point_cloud_spacing)


def cached(images):
    """`images` remembered per job key (the claims read the same EXRs many times)."""
    memo = {}

    def load(row):
        key = row["job_key"]
        if key not in memo:
            memo[key] = images(row)
        return memo[key]

    return load


def all_claims(results, images, benchmarks=None) -> list[Verdict]:
    """Every claim's verdict on a run.

    Parameters
    ----------
    results : pandas.DataFrame
        `suites.store.Store.results` of the run, ``params`` parsed (`reports.site.normalise`).
    images : callable
        ``images(row) -> reports.images.JobImages``.
    benchmarks : list, optional
        `reports.benchmarks.load_benchmark_files` (the ray share of the time).
    """
    images = cached(images)
    out = []
    for claim in CLAIMS:
        try:
            out.append(claim(results, images, benchmarks) if claim is claim_weight_mis_speed
                       else claim(results, images))
        except (ValueError, OSError, KeyError) as exc:  # an unreadable image, a malformed row: say so, go on
            out.append(Verdict(claim.__name__.removeprefix("claim_").replace("_", " "), "", "", ERROR,
                               f"{type(exc).__name__}: {exc}"))
    return out
