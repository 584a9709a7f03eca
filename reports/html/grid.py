"""Per-scene comparison grids: rows implementation × strategy; columns mean, variance, error, bias.

Python computes every number (maps, colour ranges, the Šidák bias test) and
ships them to the page as float32 arrays; the page only colours and zooms.
"""

from __future__ import annotations

import json
import math

import numpy as np
from markupsafe import Markup

from metrics.flip import flip_map
from reports.html.format import fmt
from reports.html.templates import render
from reports.images import (COLOUR_MAPS, RELATIVE_EPS, bias_map, colour_table, encode_array, half_scale, relative_error,
                            row_images)

VAR_DECADES = 4  # the variance colour bar spans at most this many decades
COLUMNS = [("mean", "Mean"), ("var", "Variance of the mean"), ("err", "Relative error"), ("sig", "Significant bias"),
           ("flip", "FLIP (HDR)")]


def group_key(row) -> tuple[str, str, str]:
    """(scene, profile or medium, resolution): one grid per key (rows of a grid share a size)."""
    params = row.get("params") if isinstance(row.get("params"), dict) else {}
    res = params.get("resolution")
    material = row["profile"] if isinstance(row.get("profile"), str) else f"medium {row.get('medium')}"
    return str(row["scene"]), str(material), f"{res[0]}×{res[1]}" if res else ""


def groups(results) -> list[tuple[tuple[str, str, str], object]]:
    """The results split by `group_key`, sorted."""
    keys = results.apply(group_key, axis=1) if len(results) else []
    out = {}
    for key, (_, row) in zip(keys, results.iterrows()):
        out.setdefault(key, []).append(row.name)
    return [(key, results.loc[idx]) for key, idx in sorted(out.items())]


def select_rows(jobs) -> list:
    """One job per (impl, strategy), in their order: the ok job with most spp (lowest seed on ties), else
    the failed one with most spp. One sort of the whole table (a sort per pair cost seconds per report)."""
    order = jobs.assign(_failed=jobs["status"] != "ok").sort_values(
        ["impl", "strategy", "_failed", "spp", "seed"], ascending=[True, True, True, False, True], kind="stable")
    first = order.drop_duplicates(["impl", "strategy"])
    return [jobs.loc[label] for label in first.index]


def _nice_up(x: float) -> float:
    e = math.floor(math.log10(x))
    for m in (1, 2, 5, 10):
        if m * 10 ** e >= x:
            return m * 10.0 ** e
    return 10.0 ** (e + 1)


def load_rows(rows: list, store_dir) -> list:
    """Each row's `JobImages`, or the text of why it has none (failed job, unreadable EXR)."""
    out = []
    for row in rows:
        if row["status"] != "ok" or not isinstance(row.get("image_path"), str):
            out.append(str(row.get("error") or "no image"))
            continue
        try:
            out.append(row_images(store_dir, row))
        except ValueError as exc:  # InputError: unreadable EXR
            out.append(str(exc))
    return out


def scene_data(rows: list, store_dir, alpha: float) -> dict:
    """The page's data for the grid of result ``rows`` (see `grid_data`)."""
    return grid_data([f"{r['impl']} · {r['strategy']}" for r in rows], load_rows(rows, store_dir),
                     [int(r["spp"]) for r in rows], alpha)


def grid_data(labels: list[str], images: list, spps: list[int], alpha: float) -> dict:
    """The page's data for one grid: per row its maps, plus the colour ranges shared by every row.

    ``images`` holds a `JobImages` or an error text per row. Per row the data has: ``mean``
    (float16, times ``meanScale``), ``logVar`` (float16 log10 of the variance of the mean),
    ``err`` (float16 channel mean of `relative_error`), ``sig`` (int8 sign of a significant
    bias, `bias_map`), ``flip`` (float16 HDR-FLIP map, metrics/flip.py), ``mask``, and ``ref``, an
    index into ``refs`` (float32 references, each stored once).
    """
    out_rows = [{"label": label} if not isinstance(im, str) else {"label": label, "error": im}
                for label, im in zip(labels, images)]
    loaded = [None if isinstance(im, str) else im for im in images]
    shapes = {im.mean.shape[:2] for im in loaded if im is not None}
    h, w = max(shapes) if shapes else (1, 1)
    variances, errors, refs = [], [], {}
    for item, im, spp in zip(out_rows, loaded, spps):
        if im is None:
            continue
        if im.mean.shape[:2] != (h, w):
            item["error"] = f"resolution {im.mean.shape[1]}x{im.mean.shape[0]} differs from the scene's {w}x{h}"
            continue
        mean = np.where(im.mask[..., None], im.mean, 0.0)
        scale = half_scale(mean)
        with np.errstate(divide="ignore", invalid="ignore"):
            log_var = np.log10(np.where(im.mask[..., None], im.var, 0.0))
        item.update(mean=encode_array(mean / scale, np.float16), meanScale=scale,
                    logVar=encode_array(log_var, np.float16), mask=encode_array(im.mask, np.uint8))
        v = im.var.mean(axis=-1)[im.mask]
        variances.append(v[(v > 0) & np.isfinite(v)])
        if im.ref is not None:
            err = relative_error(im.mean, im.ref).mean(axis=-1)
            bm = bias_map(im.mean, im.var, im.ref, im.mask, im.var_ref, alpha, spp=spp)
            ref_bytes = encode_array(np.where(im.mask[..., None], im.ref, 0.0))
            if ref_bytes not in refs:
                refs[ref_bytes] = len(refs)
            item.update(ref=refs[ref_bytes], err=encode_array(np.where(im.mask, err, 0.0), np.float16),
                        sig=encode_array(bm.sign, np.int8), sigCount=int(np.count_nonzero(bm.sign)),
                        alphaPixel=bm.alpha_pixel, pixels=int(im.mask.sum()), untested=bm.untested,
                        constant=bm.constant)
            fmap = im.flip if im.flip is not None else flip_map(im.mean, im.ref, im.mask)  # None: a black reference
            item.update(flip=encode_array(np.where(im.mask, 0.0 if fmap is None else fmap, 0.0), np.float16))
            errors.append(np.abs(err[im.mask]))
    v = np.concatenate(variances) if variances else np.array([])
    var_range = [-6.0, 0.0]
    if v.size:  # 0.5-99.5 percentiles, at most VAR_DECADES (round-off variances of 1e-30 must not flatten the map)
        hi = math.ceil(math.log10(np.percentile(v, 99.5)) * 4) / 4
        var_range = [max(math.floor(math.log10(np.percentile(v, 0.5)) * 4) / 4, hi - VAR_DECADES), hi]
        if var_range[1] <= var_range[0]:
            var_range[0] = var_range[1] - 1
    e = np.concatenate(errors) if errors else np.array([])
    err_range = _nice_up(max(float(np.percentile(e, 99)), 1e-4)) if e.size else 1.0
    return {"w": int(w), "h": int(h), "rows": out_rows, "refs": list(refs), "varRange": var_range, "errRange": err_range,
            "eps": RELATIVE_EPS, "alpha": alpha}


def colour_maps_js() -> str:
    """The colour tables the page uses, as a script (the colour bar PNGs use the same tables)."""
    maps = {name: colour_table(name).reshape(-1).tolist() for name in COLOUR_MAPS}
    return f"BENCH.colourMaps = {json.dumps(maps)};\n"


def scene_js(index: int, data: dict) -> str:
    """The data script of grid ``index``. JSON is made safe inside a script (no ``</script>``)."""
    text = json.dumps(data, separators=(",", ":")).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return f"BENCH.addScene({index}, {text});\n"


def row_facts(row) -> str:
    """The small print under a grid row's label: spp, seed and seconds where known."""
    bits = [f"{int(row['spp'])} spp"]
    if isinstance(row.get("seed"), (int, float)) and not math.isnan(row["seed"]):
        bits.append(f"seed {int(row['seed'])}")
    if isinstance(row.get("seconds"), (int, float)) and not math.isnan(row["seconds"]):
        bits.append(f"{fmt(row['seconds'])} s")
    return " · ".join(bits)


def scene_html(index: int, title: tuple[str, str, str], rows: list, data: dict) -> Markup:
    """The grid section of one scene: panels (filled by the page's script), colour bars, flip view, hover table."""
    scene, profile, _ = title
    return render("grid.html", index=index, scene=scene, profile=profile, data=data, columns=COLUMNS,
                  rows=[(row, item, row_facts(row)) for row, item in zip(rows, data["rows"])])
