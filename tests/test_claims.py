"""The talk's claims: perfect importance sampling on a flat surface in both implementations,
and every verdict of reports/claims.py on synthetic runs whose answer is known."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from bssrdf_api.errors import InputError
from bssrdf_api.registry import implementation
from bssrdf_api.scene import load_scene, parse_scene
from reference.lobes import GaussianLobe
from reference.profile import Profile, parse_profile
from reference.strategy import Strategy
from reports import claims
from reports.images import JobImages
from metrics.uniformity import uniformity

SHAPE = (16, 16)


# --- the claim itself: "for flat surfaces this results in perfect importance sampling" ---------

def _uniformly_lit_plane(resolution=8):
    data = json.loads(json.dumps(load_scene("plane").canonical))
    data.pop("occluders", None)
    data["camera"]["resolution"] = [resolution, resolution]
    return parse_scene(data)


def _plane_relvar(impl, profile="gaussian:v=0.01"):
    scene = _uniformly_lit_plane()
    result = implementation(impl).render(scene, parse_profile(profile), Strategy.parse("normal/mis/all"), 64, 0,
                                         threads=1)
    return uniformity(result.mean, result.var, result.mask, result.spp)


@pytest.mark.parametrize("impl", ["reference", "embree"])
@pytest.mark.parametrize("profile", ["gaussian:v=0.01", "cubic:R=0.3", "burley:d=0.02"])
def test_flat_plane_with_one_lobe_has_zero_variance(impl, profile):
    """Axis normal on a uniformly lit plane with one lobe: pdf_disk ∝ R, so f/p = E F(Rm) for every
    sample, and the relative variance is zero to rounding (<= 1e-20) in every lit pixel.

    Deterministic (no false positives but rounding, measured <= 5e-26). Power: a density of the
    lobe of 1.2 v against the integrand of v (the mutation below) gives one of order 1e-2, and so
    does the six-lobe skin profile (the next test), whose weight-MIS density is not ∝ R_c.
    """
    assert _plane_relvar(impl, profile)["relvar_max"] <= claims.ROUNDING_RELVAR


@pytest.mark.parametrize("impl", ["reference", "embree"])
def test_a_multi_lobe_profile_is_not_perfect_on_the_plane(impl):
    """skin: p(x) = sum_k q_k pdf_k is not proportional to every channel's R_c: relvar ~ 0.3."""
    assert _plane_relvar(impl, "skin")["relvar_median"] > 1e-2


def _wider(lobe):
    return GaussianLobe(1.2 * lobe.v, lobe.rm_k)


@pytest.mark.parametrize("impl", ["reference", "embree"])
def test_a_pdf_that_does_not_match_the_profile_is_not_perfect(impl, monkeypatch):
    """The mutation: the density p(x) of the lobe of 1.2 v against the integrand of v. f/p then
    varies with the sampled radius, and the relative variance is of order 1e-2 (> 1e-4)."""
    if impl == "reference":
        pdf_disk = GaussianLobe.pdf_disk
        monkeypatch.setattr(GaussianLobe, "pdf_disk", lambda self, r: pdf_disk(_wider(self), r))
    else:
        from impl_numpy import density
        mis_terms = density.mis_terms

        def wrong_mis_terms(profile, axis_pmf, d, r, cos):
            wider = Profile(profile.name, tuple(_wider(lobe) for lobe in profile.lobes), profile.weights)
            return mis_terms(profile, axis_pmf, d, r, cos)[0], mis_terms(wider, axis_pmf, d, r, cos)[1]

        monkeypatch.setattr(density, "mis_terms", wrong_mis_terms)
    assert _plane_relvar(impl)["relvar_median"] > 1e-4


@pytest.mark.parametrize("impl", ["reference", "embree"])
@pytest.mark.parametrize("rm_k", [4.0, 12.46, 25.0])
def test_the_truncation_multiplier_reaches_both_implementations(impl, rm_k):
    """gaussian:v=0.01,rm_k=K truncates at sqrt(K v): on the uniformly lit plane with axis normal every
    sample is E (1 - exp(-K/2)) exactly (to 1e-9), 0.865 at K = 4. An implementation that kept
    12.46 would give 0.998 there."""
    profile = parse_profile(f"gaussian:v=0.01,rm_k={rm_k}")
    assert profile.rm[0] == pytest.approx(math.sqrt(rm_k * 0.01), rel=1e-15)
    est = implementation(impl).estimate_point(_uniformly_lit_plane(), profile, Strategy.parse("normal/mis/all"),
                                              np.array([0.3, 0.2, 0.0]), 16, 0)
    assert est.value == pytest.approx(np.full(3, -math.expm1(-rm_k / 2)), rel=1e-9)


@pytest.mark.parametrize("spec, field", [("gaussian:v=0.01,rm_k=-1", "--profile gaussian:rm_k"),
                                         ("gaussian:v=0.01,rm_k=x", "--profile gaussian:rm_k"),
                                         ("cubic:R=0.3,rm_k=8", "--profile"), ("gaussian:v=0.01,k=8", "--profile")])
def test_a_bad_truncation_multiplier_names_its_field(spec, field):
    with pytest.raises(InputError) as info:
        parse_profile(spec)
    assert info.value.field == field


# --- synthetic runs -------------------------------------------------------------------------------

class Run:
    """A synthetic run: result rows and their images, built job by job."""

    def __init__(self):
        self.rows, self.images = [], {}

    def add(self, scene, profile, strategy, var, mean=1.0, impl="embree", spp=256, seconds=1.0, ref=None,
            bias_detected=0.0, seed=0):
        key = f"{impl}|{scene}|{profile}|{strategy}|{spp}|{seed}|{len(self.rows)}"
        mean = np.broadcast_to(np.asarray(mean, dtype=float), SHAPE + (3,)).copy()
        var = np.broadcast_to(np.asarray(var, dtype=float), SHAPE + (3,)).copy()
        ref_img = None if ref is None else np.broadcast_to(np.asarray(ref, dtype=float), SHAPE + (3,)).copy()
        self.images[key] = JobImages(mean=mean, var=var, mask=np.ones(SHAPE, bool), ref=ref_img)
        self.rows.append({"job_key": key, "impl": impl, "scene": scene, "profile": profile, "strategy": strategy,
                          "spp": spp, "seed": seed, "status": "ok", "seconds": seconds,
                          "image_path": f"{key}.exr", "exact_path": f"{key}.exact.exr" if ref is not None else None,
                          "params": {"resolution": list(SHAPE)}, "bias_detected": bias_detected})
        return self

    def verdict(self, claim, *args):
        frame = pd.DataFrame(self.rows) if self.rows else pd.DataFrame(columns=["status", "strategy"])
        return claim(frame, lambda row: self.images[row["job_key"]], *args)


def _relvar_image(rng, relvar, spp=256):
    """A variance-of-the-mean image whose per-pixel relative variance (mean 1) is ``relvar``."""
    return np.asarray(relvar, dtype=float) / spp * rng.uniform(0.9, 1.1, SHAPE + (3,))


def test_every_claim_says_not_measured_without_its_jobs():
    """An empty run: every row says "not measured in this run", none invents a verdict."""
    columns = list(Run().add("plane", "skin", "normal/mis/all", var=1.0).rows[0])
    verdicts = claims.all_claims(pd.DataFrame(columns=columns), lambda row: None)
    assert [v.verdict for v in verdicts] == [claims.NOT_MEASURED] * len(claims.CLAIMS)


def test_flat_perfect_holds_only_at_rounding_level():
    """Zero variance on the plane holds; a relative variance of 1e-6 (one part in 1000 per sample) does not."""
    exact = Run().add("plane", "gaussian:v=0.01", "normal/mis/all", var=1e-34)
    noisy = Run().add("plane", "gaussian:v=0.01", "normal/mis/all", var=1e-6 / 256)
    assert exact.verdict(claims.claim_flat_perfect).verdict == claims.HOLDS
    assert noisy.verdict(claims.claim_flat_perfect).verdict == claims.FAILS


def test_axis_mis_tail_on_the_sphere_and_its_cost_on_the_plane():
    """Axis normal with a heavy tail on the sphere (1% of pixels at relvar 100) against axis MIS at 2:
    the tail shrinks (holds); add a plane where axis normal has a third of MIS's variance: the
    verdict gets its condition; an axis MIS with the heavier tail does not hold."""
    rng = np.random.default_rng(1)
    heavy = np.full(SHAPE + (3,), 1.0)
    heavy.reshape(-1)[rng.choice(heavy.size, heavy.size // 50, replace=False)] = 100.0
    sphere = (Run().add("sphere", "skin", "normal/mis/all", var=_relvar_image(rng, heavy))
              .add("sphere", "skin", "mis-uniform/mis/all", var=_relvar_image(rng, 2.0)))
    assert sphere.verdict(claims.claim_axis_mis_uniform).verdict == claims.HOLDS
    sphere.add("plane", "skin", "normal/mis/all", var=_relvar_image(rng, 0.1))
    sphere.add("plane", "skin", "mis-uniform/mis/all", var=_relvar_image(rng, 0.3))
    with_plane = sphere.verdict(claims.claim_axis_mis_uniform)
    assert with_plane.verdict == claims.CONDITION and "lower mean variance in 1 of 1" in with_plane.numbers
    worse = (Run().add("sphere", "skin", "normal/mis/all", var=_relvar_image(rng, 2.0))
             .add("sphere", "skin", "mis-uniform/mis/all", var=_relvar_image(rng, heavy)))
    assert worse.verdict(claims.claim_axis_mis_uniform).verdict == claims.FAILS


@pytest.mark.parametrize("flags, expected", [(0, claims.HOLDS), (1, claims.FAILS)])
def test_arbitrary_geometry_by_the_runs_bias_test(flags, expected):
    """No axis MIS job biased (the run's Holm-corrected test, family-wise 1%): holds, and axis normal's
    bias at the corner is listed; one axis MIS job biased: does not hold; an untested job (NaN) counts
    for neither."""
    run = Run()
    for i in range(10):
        run.add(f"scene-{i}", "skin", "mis-uniform/mis/all", var=1e-4, bias_detected=float(i < flags))
    run.add("sphere", "skin", "mis-pbrt/mis/all", var=1e-4, bias_detected=math.nan)
    run.add("corner", "skin", "normal/mis/all", var=1e-4, bias_detected=1.0)
    v = run.verdict(claims.claim_arbitrary_geometry)
    assert v.verdict == expected and "on corner" in v.numbers and f"{flags} of 10 jobs biased" in v.numbers


@pytest.mark.parametrize("ratio, expected", [(1.2, claims.HOLDS), (1.0, claims.FAILS)])
def test_weight_mis_noise(ratio, expected):
    """Single lobe with 1.2x the variance of weight MIS on skin: holds; the same variance: does not.
    One lobe (gaussian) is the control and never decides the verdict."""
    rng = np.random.default_rng(2)
    run = Run()
    for scene in ("plane", "sphere"):
        run.add(scene, "skin", "mis-uniform/mis/all", var=_relvar_image(rng, 1.0))
        run.add(scene, "skin", "mis-uniform/single/all", var=_relvar_image(rng, ratio))
        run.add(scene, "gaussian:v=0.01", "mis-uniform/mis/all", var=1e-3)
        run.add(scene, "gaussian:v=0.01", "mis-uniform/single/all", var=1e-3)
    v = run.verdict(claims.claim_weight_mis_noise)
    assert v.verdict == expected and "one lobe: ×1" in v.numbers


@pytest.mark.parametrize("slower, expected", [(1.0, claims.HOLDS), (1.5, claims.FAILS)])
def test_weight_mis_speed(slower, expected):
    """Weight MIS as fast as single lobe (±2% timing noise over 4 scenes) holds; 1.5x slower does not.
    A benchmark whose ray share is 0.4 turns "holds" into a condition (the reason given does not hold)."""
    run = Run()
    for i, scene in enumerate(("plane", "sphere", "corner", "slab")):
        run.add(scene, "skin", "mis-uniform/single/all", var=1e-3, seconds=10.0)
        run.add(scene, "skin", "mis-uniform/mis/all", var=1e-3, seconds=10.0 * slower * (1 + 0.02 * (-1) ** i))
    assert run.verdict(claims.claim_weight_mis_speed).verdict == expected
    bench = [(None, {"benchmarks": [{"name": "corner", "extra_info": {"ray_time_share": 0.4}}]})]
    if expected == claims.HOLDS:
        assert run.verdict(claims.claim_weight_mis_speed, bench).verdict == claims.CONDITION


def _truncation_run(loss_at_default: float, time_slope: float):
    """A plane sweep whose exact image at rm_k loses exp(-rm_k/2) (scaled so that 12.46 loses
    ``loss_at_default``) and whose time per sample grows by ``time_slope`` per unit rm_k."""
    run = Run()
    for seed in (0, 1):
        for k in (4, 8, 12.46, 16, 25, 40):
            loss = loss_at_default * math.exp(-(k - 12.46) / 2) if k < 40 else 0.0
            profile = "gaussian:v=0.01" if k == 12.46 else f"gaussian:v=0.01,rm_k={k}"
            seconds = (1.0 + time_slope * k) * (1 + 0.01 * (-1) ** seed)
            run.add("plane", profile, "mis-uniform/mis/all", var=1e-8, mean=1 - loss, ref=1 - loss, seconds=seconds,
                    spp=1024, seed=seed)
    return run


@pytest.mark.parametrize("loss, slope, expected", [(0.002, 0.05, claims.HOLDS), (0.002, 0.0, claims.CONDITION),
                                                   (0.05, 0.05, claims.FAILS)])
def test_truncation_trade_off(loss, slope, expected):
    """Bias 0.2% at 12.46 with time rising in rm_k: holds; with flat time: a condition (nothing is
    bought); a 5% loss: does not hold. The bias is exact: -loss, from the exact images."""
    v = _truncation_run(loss, slope).verdict(claims.claim_truncation)
    assert v.verdict == expected
    point = next(p for p in v.curves["truncation"][0]["points"] if p["rm_k"] == 12.46)
    assert point["bias"] == pytest.approx(-loss, rel=1e-9)


@pytest.mark.parametrize("penalty, expected", [(1.0, claims.HOLDS), (3.0, claims.FAILS)])
def test_tight_kernels(penalty, expected):
    """Time per sample and variance flat in v: holds; a time growing linearly as log v falls, 1.8x
    at v = 1e-6 what it is at v = 0.01 (3x that at v = 1): does not."""
    rng = np.random.default_rng(3)
    run = Run()
    for e in range(-6, 1):
        seconds = 1.0 + (penalty - 1.0) * -e / 6
        run.add("plane", f"gaussian:v={10.0 ** e:g}", "mis-uniform/mis/all", var=_relvar_image(rng, 0.5),
                seconds=seconds)
    assert run.verdict(claims.claim_tight_kernels).verdict == expected


def _paired_variances(seed, ratio, n=768, tail=1.0):
    """Variance estimates (chi-square, 256 spp) of two jobs over n paired pixel-channels whose true
    variances spread over about a decade (lognormal, sigma 1) and differ by ``ratio`` (and by
    ``tail`` in the pixel-channels whose true variance is in the top 5%)."""
    rng = np.random.default_rng(seed)
    true = rng.lognormal(0.0, 1.0, n)
    factor = ratio * np.where(true >= np.percentile(true, 95), tail, 1.0)
    return factor * true * rng.chisquare(255, n) / 255, true * rng.chisquare(255, n) / 255


def test_mean_ratio_interval_rate_and_power():
    """The 95% interval of a mean-variance ratio on 400 seeds: it misses the true ratio 1 at most 8% of
    the time (nominal 5%; measured 5.8%), and a variance 3% higher (the defect, 768 pixel-channels)
    lies above 1 at least 90% of the time (measured 98%)."""
    null = [claims.mean_ratio(*_paired_variances(s, 1.0))[1:] for s in range(400)]
    power = [claims.mean_ratio(*_paired_variances(s, 1.03))[1:] for s in range(400, 800)]
    assert np.mean([not lo <= 1.0 <= hi for lo, hi in null]) <= 0.08
    assert np.mean([lo > 1.0 for lo, _ in power]) >= 0.90


def test_quantile_ratio_bootstrap_rate_and_power():
    """The percentile bootstrap of a p99 ratio over 1536 pixel-channels, on 150 seeds: it misses the
    true ratio 1 at most 10% of the time (nominal 5%; measured 0%: conservative here), and a tail 1.2x
    heavier (the defect: the noisiest 5% of pixels 1.2x noisier) lies above 1 at least 90% of the
    time (measured 96%). Quantiles by nearest rank."""
    def interval(seed, tail):
        return claims.bootstrap_ratio(*_paired_variances(seed, 1.0, 1536, tail=tail), claims.p99,
                                      draws=200, seed=seed)[1:]

    null = [interval(s, 1.0) for s in range(150)]
    power = [interval(s, 1.2) for s in range(150, 300)]
    assert np.mean([not lo <= 1.0 <= hi for lo, hi in null]) <= 0.10
    assert np.mean([lo > 1.0 for lo, _ in power]) >= 0.90


def test_the_section_has_a_card_per_claim_with_links_and_the_curves():
    """The rendered section: one card per claim, a link to the grid of the jobs it used (#scene-N as
    the report numbers them), the truncation curve as inline SVG, a plot of the evidence for each
    measured claim with its numbers in a collapsed <details>, and "not measured in this run" for the
    claims the run has no jobs for."""
    from reports.html.claims import claims_section, grid_anchors, plain_text

    run = _truncation_run(0.002, 0.05)
    frame = pd.DataFrame(run.rows)
    html = str(claims_section(frame, lambda row: run.images[row["job_key"]]))
    assert html.count('<article class="claim" id="claim-') == html.count("<details>") == len(claims.CLAIMS)
    assert html.count('<figure class="evidence">') == 1  # the truncation's (these rows have no bias_p_run)
    anchor = grid_anchors(frame)[run.rows[0]["job_key"]][0]
    assert f'href="#scene-{anchor}"' in html and "<svg" in html
    assert "Rm = √(12.46 v) balances accuracy and speed" in plain_text(html)
    # measured: the truncation, and arbitrary geometry (the sweep's jobs are unbiased axis MIS jobs)
    assert plain_text(html).count(claims.NOT_MEASURED) == len(claims.CLAIMS) - 2


def test_a_new_claim_gets_its_card_plot_and_details_from_its_verdict(monkeypatch):
    """A claim added to CLAIMS needs no display code: its Verdict's evidence becomes the plot (one mark
    per point, the threshold's line labelled), its summary the sentence, its numbers the details."""
    from reports.html.claims import claims_section, plain_text

    evidence = claims.Evidence("ratio", (("pair one", 0.8, 0.7, 0.9), ("pair two", 1.2, 1.1, 1.4)), 1.0)
    new = claims.Verdict("A new claim", "q", "m", claims.HOLDS, "all the numbers", evidence=evidence,
                         summary="One sentence.")
    monkeypatch.setattr(claims, "CLAIMS", (lambda results, images: new,))
    html = str(claims_section(pd.DataFrame(Run().rows), lambda row: None))
    text = plain_text(html)
    assert 'class="evidence"' in html and html.count("<title>pair ") == 2 and "1 (below is the claim)" in text
    assert "One sentence." in text and "all the numbers" in html.split("<details>")[1]


def test_weight_mis_speed_uses_cpu_time_where_the_jobs_record_it():
    """Wall times scattered ×0.5–2 by other work, CPU times equal: the CPU times decide (holds)."""
    run = Run()
    for i, scene in enumerate(("plane", "sphere", "corner", "slab")):
        for lobe, wall in (("single", 10.0), ("mis", 10.0 * 2.0 ** (-1) ** i)):
            run.add(scene, "skin", f"mis-uniform/{lobe}/all", var=1e-3, seconds=wall)
            run.rows[-1].update(cpu_seconds=8.0, ray_time_share=0.6)
    v = run.verdict(claims.claim_weight_mis_speed)
    assert v.verdict == claims.HOLDS and "CPU time" in v.numbers and "ray share" in v.numbers


@pytest.mark.parametrize("impl", ["reference", "embree"])
def test_timing_of_a_render(impl):
    """The fast path reports its CPU time and the share of it inside Embree (0 < share < 1); the
    reference reports neither (NaN), and the claims fall back on wall-clock seconds."""
    from metrics.timing import timing

    result = implementation(impl).render(_uniformly_lit_plane(4), parse_profile("gaussian:v=0.01"),
                                         Strategy.parse("mis-uniform/mis/all"), 8, 0, threads=1)
    t = timing(result)
    if impl == "embree":
        assert t["cpu_seconds"] > 0 and 0 < t["ray_time_share"] < 1
    else:
        assert math.isnan(t["cpu_seconds"]) and math.isnan(t["ray_time_share"])


def test_uniformity_of_a_known_image():
    """relvar = var × spp / mean²: 266 lit pixel-channels at 2 and one at 50 give median 2, p99 2 (one
    in 267 lies above the 99th percentile) and max 50; a pixel in shadow (mean < 1e-3 of the top, relvar
    1e12) and the pixels the camera does not see are left out."""
    mean = np.ones((10, 10, 3))
    var = np.full((10, 10, 3), 2.0 / 64)
    var[0, 0, 0] = 50.0 / 64
    mean[9, 9], var[9, 9] = 1e-6, 1.0   # in shadow: relvar 1e12, not lit
    mask = np.ones((10, 10), bool)
    mask[5] = False                     # unseen
    u = uniformity(mean, var, mask, 64)
    assert u["relvar_median"] == pytest.approx(2.0) and u["relvar_max"] == pytest.approx(50.0)
    assert u["relvar_p99"] == pytest.approx(2.0)


def test_a_claim_whose_images_cannot_be_read_says_so():
    """An unreadable image makes its claims say "not computed" with the reason; the others go on."""
    run = Run().add("plane", "gaussian:v=0.01", "normal/mis/all", var=1e-34)

    def unreadable(row):
        raise InputError("image", "cannot be read")

    verdicts = claims.all_claims(pd.DataFrame(run.rows), unreadable)
    assert verdicts[0].verdict == claims.ERROR and "cannot be read" in verdicts[0].numbers
    assert {v.verdict for v in verdicts[1:]} <= {claims.NOT_MEASURED, claims.HOLDS}


@pytest.mark.parametrize("suite", ["claims", "nightly"])
def test_the_suite_carries_every_claims_jobs(suite):
    """Every claim finds the jobs it needs in the suite: on a synthetic run of the suite's own job list
    (small flat images, the exact references where the jobs compare), no row says "not measured".
    Catches: a suite edit that drops a group a claim needs, or a claim that no longer matches its jobs."""
    from suites.suite import load_suite

    rng = np.random.default_rng(4)
    run = Run()
    for job in load_suite(suite).jobs:
        if job.profile is None:
            continue
        lobe = claims.one_gaussian(job.profile)
        loss = math.exp(-lobe.rm_k / 2) if lobe is not None and lobe.rm_k < claims.UNTRUNCATED_RM_K else 0.0
        run.add(job.scene, job.profile, job.strategy, var=_relvar_image(rng, 1.0, job.spp), impl=job.impl,
                spp=job.spp, seed=job.seed, seconds=1e-6 * job.spp, ref=1.0 - loss if job.compare == "exact" else None)
        run.rows[-1]["params"] = {**job.params, "resolution": list(job.resolution) if job.resolution else None}
        run.rows[-1].update(point_bytes=1.0, point_count=1.0)
    verdicts = run.verdict(claims.all_claims)
    # the point-cloud rows are measured by the claims and point-clouds suites, not by the nightly
    skipped = {claims.claim_point_cloud_memory, claims.claim_point_cloud_spacing} if suite == "nightly" else set()
    names = {c(pd.DataFrame(columns=["status", "strategy", "profile"]), None).claim for c in skipped}
    assert [v.claim for v in verdicts if v.verdict in (claims.NOT_MEASURED, claims.ERROR) and v.claim not in names] == []


# --- the point-cloud rows (reports/point_cloud_rows.py) -------------------------------------------

POINT_CLOUD_VS = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
RATIOS = (0.1, 0.2, 0.4, 0.8, 1.6)


def _point_cloud_run(spacing_error, disk_seconds=lambda v: 1.0, limit=None, ratios=RATIOS):
    """The point cloud's sweep with relative error ``spacing_error(s, v)`` (uniform over the image), each point
    standing for 80 bytes of a 4 mm² plane, refused past ``limit`` bytes; the disk method at 64 spp with 0.5%
    relative error taking ``disk_seconds(v)``."""
    run = Run()
    for scene in ("plane", "sphere"):
        for v in POINT_CLOUD_VS:
            profile = f"gaussian:v={v:g}"
            for r in ratios:
                s = r * math.sqrt(v)
                count = 4.0 / s**2
                run.add(scene, profile, "point-cloud", var=0.0, mean=1.0 + spacing_error(s, v), impl="point-cloud",
                        spp=1, ref=1.0)
                run.rows[-1].update(params={"resolution": list(SHAPE), "spacing": s, "epsilon": 0.0},
                                    point_bytes=80 * count, point_count=count, cpu_seconds=1e-7 * count)
                if limit is not None and 80 * count > limit:
                    run.rows[-1].update(status="failed", error=f"InputError: spacing: {s:g} mm needs {count:,.0f} "
                                                                f"points = {80 * count:,.0f} bytes, over the limit")
            run.add(scene, profile, "mis-uniform/mis/all", var=0.0, mean=1.005, spp=64, ref=1.0)
            run.rows[-1].update(cpu_seconds=disk_seconds(v))
    return run


def _stratified(s, v):
    return (s * s / v) / math.sqrt(48 * math.pi)


def test_point_cloud_rows_hold_where_the_spacing_follows_the_kernel():
    """Errors (s²/v)/sqrt(48π) (the stratified rate): 1% at s = 0.35 √v at every v, so the point count and
    bytes grow as 1/v; the disk method's time is the same at every v: both rows hold, and the spacing for
    1% reads 0.35 at every v."""
    run = _point_cloud_run(_stratified)
    memory = run.verdict(claims.claim_point_cloud_memory)
    spacing = run.verdict(claims.claim_point_cloud_spacing)
    assert memory.verdict == claims.HOLDS and "0 bytes per scene" in memory.numbers
    assert spacing.verdict == claims.HOLDS, spacing.numbers
    assert spacing.numbers.count("0.35 at v=") == 2 * len(POINT_CLOUD_VS)


def test_point_cloud_rows_follow_their_numbers():
    """A point cloud that reaches 1% at 10 √v (a sweep to 25.6 √v) needs no tight spacing: the spacing row holds
    only with a condition; one whose error depends on the spacing in mm alone (1% at 0.01 mm at every v) needs
    no more memory for tighter kernels where the sweep can tell: the memory row holds with a condition; a disk
    method whose time grows steadily as v falls (2.5 s at v = 1e-6 against 1.5 s at 0.01) fails the spacing
    row; a limit that refuses the finest spacings is estimated and said."""
    loose = _point_cloud_run(lambda s, v: 0.01 * (s / (10 * math.sqrt(v))) ** 2, ratios=RATIOS + (6.4, 25.6))
    assert loose.verdict(claims.claim_point_cloud_spacing).verdict == claims.CONDITION
    flat = _point_cloud_run(lambda s, v: (s / 0.01) ** 2 * 0.01)
    assert flat.verdict(claims.claim_point_cloud_memory).verdict == claims.CONDITION
    slow = _point_cloud_run(_stratified, disk_seconds=lambda v: 1.0 - 0.25 * math.log10(v))
    assert slow.verdict(claims.claim_point_cloud_spacing).verdict == claims.FAILS
    limited = _point_cloud_run(_stratified, limit=80 * 4.0 / (0.5 * 1e-3) ** 2)
    v = limited.verdict(claims.claim_point_cloud_spacing)
    assert "estimated" in v.numbers and "point sets refused for memory" in v.numbers
    assert limited.verdict(claims.claim_point_cloud_memory).verdict == claims.HOLDS
