"""Suite files: the built-in suites are valid and cover what they promise; bad files name the field."""

import pytest

from bssrdf_bench.cli import main
from bssrdf_api.errors import InputError
from bssrdf_api.scene import BUILTIN_SCENES
from reports.figure1 import PANELS, RESOLUTION
from suites.suite import BUILTIN_SUITES, load_suite, parse_suite

GROUP = {"scenes": ["plane"], "implementations": ["reference"], "profiles": ["gaussian:v=0.01"],
         "strategies": ["mis-uniform/mis/all"], "spp": [4]}


@pytest.mark.parametrize("name", BUILTIN_SUITES)
def test_builtin_suites_load(name):
    """Every built-in suite parses, and its job keys are unique."""
    suite = load_suite(name)
    assert suite.jobs and len({job.key for job in suite.jobs}) == len(suite.jobs)


def test_smoke_covers_every_scene_with_every_implementation():
    """smoke: each built-in scene is rendered by reference, embree and mitsuba, at small size and low spp;
    besides, the four panels of the talk's Figure 1 (reports/figure1.py) at their size."""
    jobs = load_suite("smoke").jobs
    assert {(job.scene, job.impl) for job in jobs} == {(s, i) for s in BUILTIN_SCENES
                                                       for i in ("reference", "embree", "mitsuba")}
    figure1 = [job for job in jobs if job.resolution == RESOLUTION]
    assert sorted((j.profile, j.strategy, j.spp) for j in figure1) == sorted((p.profile, p.strategy, p.spp)
                                                                            for p in PANELS)
    assert all(job.resolution == (16, 16) and job.spp <= 128 for job in jobs if job not in figure1)


def test_convergence_series_is_powers_of_two():
    suite = parse_suite({"name": "c", "groups": [{**{k: v for k, v in GROUP.items() if k != "spp"},
                                                  "convergence": {"max_spp": 1024}}]})
    assert [job.spp for job in suite.jobs] == [2**k for k in range(11)]


def test_duplicate_jobs_across_groups_run_once():
    assert len(parse_suite({"name": "d", "groups": [GROUP, GROUP]}).jobs) == 1


@pytest.mark.parametrize("change, field", [
    ({"spp": [0]}, "groups[0].spp"),
    ({"spp": "many"}, "groups[0].spp"),
    ({"implementations": ["no-such-renderer"]}, "groups[0].implementations[0]"),
    ({"implementations": ["reference", "mitsuba"]}, "groups[0].implementations"),
    ({"strategies": ["sideways/mis/all"]}, "groups[0].strategies[0]"),
    ({"profiles": ["gaussian:v=-1"]}, "groups[0].profiles[0]"),
    ({"scenes": ["no-such-scene.toml"]}, "groups[0].scenes[0]"),
    ({"resolution": [16]}, "groups[0].resolution"),
    ({"convergence": {"max_spp": 1000}}, "groups[0].spp"),
    ({"media": ["sigma_t=1,albedo=0.5"]}, "groups[0].media"),
    ({"colour": "red"}, "groups[0].colour"),
    ({"compare": "ground-truth"}, "groups[0].compare"),
    ({"implementations": ["mitsuba"], "profiles": None, "strategies": None, "media": ["sigma_t=20,albedo=0.99"],
      "spp": [1]}, "groups[0].spp"),
    ({"implementations": ["mitsuba"], "profiles": None, "strategies": None, "media": ["sigma_t=-1,albedo=0.99"]},
     "groups[0].media[0]"),
])
def test_invalid_group_names_the_field(change, field):
    group = {key: value for key, value in {**GROUP, **change}.items() if value is not None}
    with pytest.raises(InputError) as err:
        parse_suite({"name": "bad", "groups": [group]}, source="bad.toml")
    assert err.value.field == f"suite bad.toml: {field}"


def test_invalid_suite_file_exits_2_with_a_message(tmp_path, capsys):
    """The CLI turns a bad suite into one line on stderr and exit code 2, and writes no store."""
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n[[groups]]\nscenes = ["plane"]\nimplementations = ["reference"]\n'
                    'profiles = ["skin"]\nstrategies = ["mis-uniform/mis/all"]\nspp = [-3]\n')
    store = tmp_path / "store.sqlite"
    assert main(["run", str(path), "--store", str(store)]) == 2
    err = capsys.readouterr().err
    assert "groups[0].spp" in err and err.count("\n") == 1
    assert not store.exists()
