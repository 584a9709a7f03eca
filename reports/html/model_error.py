"""Profile fit and model error: the BSSRDF against the volumetric ground truth, per scene, with maps.

Reads what `bssrdf-bench model-error --out DIR` writes: ``DIR/summary.json``
and, per scene, ``DIR/<scene>/{ground_truth,bssrdf}.exr`` (the BSSRDF image
already divided by π, SPEC §1). Each scene becomes a comparison grid of two
rows: the ground truth, and the BSSRDF with its error and significant-bias
maps against the ground truth (the ground truth's own variance included).
"""

from __future__ import annotations

from pathlib import Path

from reports.html.grid import grid_data, scene_html, scene_js
from reports.images import load_job_images


def model_error_grids(summary_path, summary: dict, first_index: int, alpha: float) -> tuple[list[str], dict]:
    """The grids (HTML) and their data scripts for one model-error summary; none if its EXRs are absent."""
    root = Path(summary_path).parent
    grids, scripts = [], {}
    scenes = summary.get("scenes") if isinstance(summary.get("scenes"), dict) else {}
    for name in scenes:
        folder = root / str(name)
        if not ((folder / "ground_truth.exr").is_file() and (folder / "bssrdf.exr").is_file()):
            continue
        try:
            gt = load_job_images(folder, "ground_truth.exr")
            bssrdf = load_job_images(folder, "bssrdf.exr", "ground_truth.exr")
        except ValueError:  # InputError: unreadable EXR; the summary table still shows the numbers
            continue
        metrics = scenes[name] if isinstance(scenes[name], dict) else {}
        rows = [{"impl": "mitsuba", "strategy": "volpath (ground truth)", "spp": summary.get("spp", 0),
                 "seed": None, "seconds": metrics.get("gt_seconds"), "status": "ok"},
                {"impl": "BSSRDF (fitted profile)", "strategy": str(summary.get("strategy", "")),
                 "spp": summary.get("bssrdf_spp", 0), "seed": None, "seconds": metrics.get("bssrdf_seconds"),
                 "status": "ok"}]
        index = first_index + len(grids)
        data = grid_data([f"{r['impl']} · {r['strategy']}" for r in rows], [gt, bssrdf],
                         [int(r["spp"] or 0) for r in rows], alpha)
        scripts[f"data/scene-{index}.js"] = scene_js(index, data)
        grids.append(scene_html(index, (str(name), f"model error against {summary.get('medium', '')}", ""), rows, data))
    return grids, scripts
