"""model-error end to end on the plane: the fitted profile reproduces the medium's ground truth within noise."""

import json
import subprocess
import sys
from pathlib import Path

from bssrdf_api.exr import read_exr

BENCH = str(Path(sys.executable).with_name("bssrdf-bench"))


def test_plane_model_error_is_within_noise(tmp_path):
    """Fit at 256 spp, compare at 64 spp: chi^2 of 8x8 block means below 4, mean relative error below 5%.

    The plane is where the fitted profile is exact up to the fit's own noise,
    so the two images agree within their noise plus the fit's. At these sample
    counts the fit's error is about the size of a block's noise (chi^2 ~ 2 at
    these fixed seeds; 1.2 with the command's defaults); a missing or doubled
    factor pi gives a chi^2 in the hundreds and a mean relative error of -68%
    or +214%.
    """
    out = tmp_path / "me"
    proc = subprocess.run([BENCH, "model-error", "--medium", "sigma_t=20,albedo=0.99", "--scenes", "plane",
                           "--spp", "64", "--bssrdf-spp", "64", "--fit-spp", "256", "--out", str(out),
                           "--cache-dir", str(tmp_path / "cache")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    plane = summary["scenes"]["plane"]
    assert plane["chi2_per_block"] < 4.0, plane
    assert abs(plane["mean_signed_relative_error"]) < 0.05, plane
    channels, _ = read_exr(out / "plane" / "error.exr")
    assert {"R", "G", "B", "z.R", "mask"} <= set(channels)
    assert (out / "profile.toml").is_file() and (out / "plane" / "bssrdf.exr").is_file()
