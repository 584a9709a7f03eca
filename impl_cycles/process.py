"""Running the child: one Blender process per call, its renders read back as arrays.

bpy is one global Blender state per process and cannot share numpy with the harness
(`impl_cycles.install`), so every call starts a fresh child (about 1 s of start-up): the pool's and
Dask's workers, and threads, can all render at once without touching each other's Blender.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from impl_cycles.install import child_command


class CyclesFailed(RuntimeError):
    """The child process exited with an error (its last lines of output are the message)."""


def run_child(job: dict, blend: str | None = None, export_samples: int = 0) -> tuple[np.ndarray, dict]:
    """Render `job` (impl_cycles.job.scene_job): Cycles' values and coverage (renders, H, W, 4) float64 (RGB,
    alpha: the object seen) and each render's seconds, {"wall": [...], "cpu": [...]} (the child's CPU time). With `blend`, the scene is first saved there as a
    .blend file set to `export_samples`."""
    with tempfile.TemporaryDirectory(prefix="bssrdf-cycles-") as tmp:
        tmp = Path(tmp)
        (tmp / "job.json").write_text(json.dumps(dict(job, blend=blend, export_samples=export_samples)))
        done = subprocess.run(child_command(str(tmp / "job.json"), str(tmp)), capture_output=True, text=True)
        if done.returncode != 0:
            tail = "\n".join((done.stderr or done.stdout).strip().splitlines()[-5:])
            raise CyclesFailed(f"the Cycles process exited with {done.returncode}: {tail}")
        if not job["seeds"]:
            return np.zeros((0,)), {"wall": [], "cpu": []}
        renders = np.stack([np.load(tmp / f"render-{k}.npy") for k in range(len(job["seeds"]))]).astype(np.float64)
        return renders, json.loads((tmp / "seconds.json").read_text())
