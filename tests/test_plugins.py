"""Plug-ins: the example package through `run` on the pool and on Dask, failures, the registry.

The example package (examples/plugin-sampler) is registered through a
``.dist-info`` on PYTHONPATH (tests/plugins.py), as ``pip install`` would.

Statistics of `test_example_through_the_pool` (slab, skin, 16 x 16 pixels,
1024 spp, each job's bias test at 1%), measured over seeds 100-299
(docs/plugins.md): the correct strategy is flagged in 2 of 200 (the
false-positive rate, 1.0%), the one without the ``|x - P| < Rm_k`` cut in 200
of 200 (power ~1), with a relative bias of -6.95% (sd 0.53% over seeds).
The test runs seed 0.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from bssrdf_api import registry
from bssrdf_api.contract import ContractError, check_result
from bssrdf_api.errors import InputError
from bssrdf_api.results import RenderResult
from suites.store import Store
from tests.plugins import EXAMPLE, EXAMPLE_STRATEGIES, ROOT, env_with, example_site, register

SUITE = """name = "plugins"
resolution = [16, 16]
[[groups]]
scenes = ["slab"]
implementations = ["embree", "example-disk", "example-nocut"]
profiles = ["skin"]
strategies = ["mis-uniform/mis/all"]
spp = [1024]
"""

BROKEN = '''"""Plug-ins that break the render contract, one way each."""
import numpy as np
from bssrdf_api.results import RenderResult

def _result(scene, mean=None, var=None):
    w, h = scene.camera.resolution
    return RenderResult(mean=np.zeros((h, w, 3)) if mean is None else mean,
                        var=np.zeros((h, w, 3)) if var is None else var,
                        mask=np.ones((h, w), bool), spp=4, seconds=0.0, probe_rays=0)

class raises:
    def render(scene, profile, strategy, spp, seed, progress=False, threads=None):
        raise RuntimeError("my sampler fell over")

class bad_shape:
    def render(scene, profile, strategy, spp, seed, progress=False, threads=None):
        return _result(scene, mean=np.zeros((3, 3, 3)))

class nan_var:
    def render(scene, profile, strategy, spp, seed, progress=False, threads=None):
        w, h = scene.camera.resolution
        return _result(scene, var=np.full((h, w, 3), np.nan))
'''


def bench(env, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", "bssrdf_bench", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def run_suite(tmp_path, env, suite_text, *where):
    (tmp_path / "suite.toml").write_text(suite_text)
    store = tmp_path / "store" / "s.sqlite"
    done = bench(env, "run", tmp_path / "suite.toml", "--store", store, *where, "--json")
    assert done.returncode in (0, 1), done.stderr
    out = json.loads(done.stdout)
    return out, Store(store, create=False).results(out["run_id"]).set_index("impl")


def test_example_through_the_pool(tmp_path):
    env = env_with(example_site(tmp_path), EXAMPLE)
    out, jobs = run_suite(tmp_path, env, SUITE, "--workers", "2")
    assert out["failed"] == 0
    assert jobs.loc["example-disk", "bias_detected"] == 0
    assert jobs.loc["example-nocut", "bias_detected"] == 1
    nocut = jobs.loc["example-nocut"]
    assert nocut["bias_ci_high"] < 0  # darker, as Cycles' missing cut makes it
    report = (tmp_path / "store" / "reports" / out["run_id"] / "index.html").read_text()
    summary = re.search(r'<table class="summary">.*?</table>', report, re.S).group(0)  # "biased (detected)"
    assert "example-nocut · mis-uniform/mis/all</small>" in summary
    assert "example-disk · mis-uniform/mis/all</small>" not in summary


def test_example_on_dask(tmp_path):
    env = env_with(example_site(tmp_path), EXAMPLE)
    suite = SUITE.replace('"embree", ', "").replace("[1024]", "[64]")
    out, jobs = run_suite(tmp_path, env, suite, "--dask-local", "2")
    assert out["failed"] == 0
    assert set(jobs.index) == {"example-disk", "example-nocut"}


def test_broken_plugins_fail_their_jobs_only(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "broken_plugins.py").write_text(BROKEN)
    register(site, "broken", {"bssrdf_bench.implementations": {
        "raises": "broken_plugins:raises", "bad-shape": "broken_plugins:bad_shape",
        "nan-var": "broken_plugins:nan_var", "missing": "no_such_module:render"}})
    suite = (SUITE.replace('"example-disk", "example-nocut"', '"raises", "bad-shape", "nan-var", "missing"')
             .replace("[1024]", "[8]").replace("skin", "gaussian:v=0.01"))
    out, jobs = run_suite(tmp_path, env_with(site), suite, "--workers", "1")
    assert out["failed"] == 4
    assert jobs.loc["embree", "status"] == "ok"
    errors = jobs["error"]
    assert "implementation 'raises' raised RuntimeError: my sampler fell over" in errors["raises"]
    assert "'bad-shape' broke the render contract: mean has shape (3, 3, 3)" in errors["bad-shape"]
    assert "'nan-var' broke the render contract" in errors["nan-var"] and "NaN" in errors["nan-var"]
    assert "plug-in 'missing' (no_such_module:render) cannot be loaded: ModuleNotFoundError" in errors["missing"]


def test_unknown_name_lists_the_available_ones(tmp_path):
    env = env_with(example_site(tmp_path), EXAMPLE)
    done = bench(env, "render", "--scene", "plane", "--impl", "nope", "--out", tmp_path / "x.exr")
    assert done.returncode == 2
    assert done.stderr.strip() == ("bssrdf-bench render: error: --impl: must be one of reference, embree, "
                                   "point-cloud, cycles, example-disk, example-nocut, got 'nope'")
    assert not (tmp_path / "x.exr").exists()
    (tmp_path / "suite.toml").write_text(SUITE.replace('"embree", ', '"nope", '))
    done = bench(env, "run", tmp_path / "suite.toml", "--store", tmp_path / "s.sqlite")
    assert done.returncode == 2 and "implementations[0]: must be one of" in done.stderr
    assert "example-nocut" in done.stderr and not (tmp_path / "s.sqlite").exists()


@pytest.fixture
def on_path(tmp_path, monkeypatch):
    """Register entry points for this process: ``on_path({group: {name: value}}, {module: source})``."""
    written = []

    def add(entry_points, modules=None):
        site = tmp_path / "site-inproc"
        site.mkdir(exist_ok=True)
        for name, text in (modules or {}).items():
            (site / f"{name}.py").write_text(text)
            written.append(name)
        register(site, "inproc", entry_points)
        monkeypatch.syspath_prepend(str(site))
        registry._entry_points.cache_clear()
    yield add
    registry._entry_points.cache_clear()
    for name in written:  # the next test's module of the same name is another file
        sys.modules.pop(name, None)


def test_a_strategy_without_its_methods_is_refused(on_path):
    on_path({"bssrdf_bench.strategies": {"half": "half_hook"}}, {"half_hook": "def sample_probes(*a): pass\n"})
    with pytest.raises(InputError, match="strategy 'half' lacks weigh"):
        registry.implementation("half")


def test_a_name_in_both_groups_is_refused(on_path):
    on_path({"bssrdf_bench.strategies": {"twice": "json"}, "bssrdf_bench.implementations": {"twice": "json"}})
    with pytest.raises(InputError, match="registered both as an implementation"):
        registry.implementation("twice")


def docs_example() -> str:
    """The 30-line strategy of docs/plugins.md, as written there."""
    text = (ROOT / "docs" / "plugins.md").read_text()
    return text.split("```python\n# my_sampler.py\n", 1)[1].split("```", 1)[0]


@pytest.mark.parametrize("density_scale, unbiased", [(1.0, True), (1.1, False)])
def test_the_docs_example_is_unbiased(on_path, density_scale, unbiased):
    """z of the estimate at a corner point against the exact value, 100000 samples (grey profile:
    one test): |z| < 4 holds with probability 1 - 6e-5 for an unbiased estimator; the density
    scaled by 1.1 (a -9% bias, relative stderr 0.9%) gives |z| ~ 10."""
    from reference.exact import exact_value
    from reference.profile import parse_profile
    from reference.strategy import Strategy
    from bssrdf_api.scene import load_scene

    mutated = docs_example().replace("return profile.Rd(d), p", f"return profile.Rd(d), {density_scale} * p")
    on_path({"bssrdf_bench.strategies": {"my-disk": "my_sampler:SAMPLER"}}, {"my_sampler": mutated})
    scene, profile, point = load_scene("corner"), parse_profile("gaussian:v=0.01"), np.array([0.5, 0.1, 0.2])
    est = registry.implementation("my-disk").estimate_point(scene, profile, Strategy(), point, 100_000, seed=1)
    z = (est.value - exact_value(scene, profile, point)) / est.stderr
    assert (np.abs(z).max() < 4) == unbiased, z


def test_the_strategy_host_gives_the_same_image_on_any_thread_count(on_path, monkeypatch):
    from reference.profile import parse_profile
    from reference.strategy import Strategy
    from bssrdf_api.scene import load_scene

    monkeypatch.syspath_prepend(str(EXAMPLE))
    on_path(EXAMPLE_STRATEGIES)
    scene, profile = load_scene("corner").with_resolution((40, 24)), parse_profile("skin")  # 3 x 2 tiles
    one, two = (registry.implementation("example-disk").render(scene, profile, Strategy(), 16, 3, threads=t)
                for t in (1, 2))
    assert np.array_equal(one.mean, two.mean) and np.array_equal(one.batches, two.batches)
    assert np.array_equal(one.tail, two.tail) and one.mask.sum() > 0


def _result(mean, var):
    return RenderResult(mean=mean, var=var, mask=np.ones(mean.shape[:2], bool), spp=4, seconds=0.0, probe_rays=0)


def test_contract_allows_inf_variance_and_nan_means():
    mean = np.ones((2, 3, 3))
    var = np.full((2, 3, 3), np.inf)  # one sample: the variance of the mean is undefined
    mean[0, 0, 0], var[0, 0, 0] = np.nan, np.nan  # a NaN estimate is counted by nan_count, not refused
    assert check_result("x", _result(mean, var), (3, 2)) is not None


@pytest.mark.parametrize("var, problem", [(-1e-9, "negative"), (np.nan, "NaN")])
def test_contract_refuses_bad_variances(var, problem):
    with pytest.raises(ContractError, match=problem):
        check_result("x", _result(np.ones((2, 3, 3)), np.full((2, 3, 3), var)), (3, 2))


def test_contract_refuses_batches_of_another_image():
    result = _result(np.ones((2, 3, 3)), np.ones((2, 3, 3)))
    result.batches = np.ones((3, 2, 16, 3))
    with pytest.raises(ContractError, match=r"batches has shape \(3, 2, 16, 3\)"):
        check_result("x", result, (3, 2))


def test_contract_refuses_a_transposed_image():
    with pytest.raises(ContractError, match=r"mean has shape \(3, 2, 3\), the camera needs \(2, 3, 3\)"):
        check_result("x", _result(np.ones((3, 2, 3)), np.ones((3, 2, 3))), (3, 2))
