"""Medium specs and files: valid forms parse, malformed ones name their field (and the CLI exits 2)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from impl_mitsuba.medium import parse_medium
from bssrdf_api.errors import InputError

BENCH = str(Path(sys.executable).with_name("bssrdf-bench"))


def test_scalar_and_per_channel_specs():
    m = parse_medium("sigma_t=20,albedo=0.99")
    np.testing.assert_array_equal(m.sigma_t, [20, 20, 20])
    assert (m.g, m.boundary) == (0.0, "null")
    m = parse_medium("sigma_t=20:25:30,albedo=0.99:0.95:0.9,g=0.3,boundary=dielectric:1.4")
    np.testing.assert_array_equal(m.sigma_t, [20, 25, 30])
    np.testing.assert_array_equal(m.albedo, [0.99, 0.95, 0.9])
    assert (m.g, m.boundary, m.ior) == (0.3, "dielectric", 1.4)
    assert parse_medium(m.spec).spec == m.spec


def test_toml_file_equals_spec(tmp_path):
    path = tmp_path / "milk.toml"
    path.write_text('name = "milk"\nsigma_t = [20, 25, 30]\nalbedo = 0.99\ng = 0.3\n')
    m = parse_medium(path)
    assert m.name == "milk"
    assert m.spec == parse_medium("sigma_t=20:25:30,albedo=0.99,g=0.3").spec


@pytest.mark.parametrize("spec, field", [
    ("sigma_t=0,albedo=0.5", "sigma_t"),
    ("sigma_t=-3,albedo=0.5", "sigma_t"),
    ("sigma_t=nan,albedo=0.5", "sigma_t"),
    ("sigma_t=1:2,albedo=0.5", "sigma_t"),
    ("sigma_t=1,albedo=1.5", "albedo"),
    ("sigma_t=1,albedo=0.5:0.5:-0.1", "albedo"),
    ("sigma_t=1,albedo=nan", "albedo"),
    ("sigma_t=1,albedo=0.5,g=1", "g"),
    ("sigma_t=1,albedo=0.5,boundary=glass", "boundary"),
    ("sigma_t=1,albedo=0.5,colour=red", "colour"),
    ("albedo=0.5", "sigma_t"),
])
def test_malformed_medium_names_the_field(spec, field):
    with pytest.raises(InputError) as err:
        parse_medium(spec)
    assert field in err.value.field


@pytest.mark.parametrize("spec, field", [("sigma_t=0,albedo=0.5", "sigma_t"), ("sigma_t=1,albedo=1.5", "albedo"),
                                         ("sigma_t=nan,albedo=0.5", "sigma_t"),
                                         ("sigma_t=10,albedo=0.9,boundary=dielectric:1.4", "boundary")])
def test_cli_bad_medium_exits_2_with_one_line(tmp_path, spec, field):
    """The ground-truth command rejects the medium before rendering: exit 2, one line naming the field.

    A dielectric boundary parses but cannot be rendered under directional lights (docs/mitsuba.md).
    """
    out = tmp_path / "gt.exr"
    proc = subprocess.run([BENCH, "ground-truth", "--scene", "sphere", "--medium", spec, "--spp", "4",
                           "--out", str(out), "--cache-dir", str(tmp_path / "cache")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], proc.stderr
    assert not out.exists() and not (tmp_path / "cache").exists()
