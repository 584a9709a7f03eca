"""What the report's sections are built from: one run of the store, its baseline and its history."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from reports.images import JobImages, row_images
from reports.perf_history import Rule
from reports.regression import Comparison


@dataclass
class Group:
    """The jobs of one comparison grid: ``key`` (scene, profile or medium, resolution), all its
    ``jobs`` and the ``rows`` it shows (one per implementation × strategy); ``index`` names its
    anchor ``scene-<index>`` and data script ``data/scene-<index>.js``."""

    index: int
    key: tuple[str, str, str]
    jobs: pd.DataFrame
    rows: list

    @property
    def title(self) -> str:
        return " · ".join(k for k in self.key if k)


@dataclass
class ReportContext:
    """The inputs of every section builder (`reports.site.SECTIONS`).

    ``scripts`` maps a data script's path in the site (``data/….js``) to its text; a section
    that ships data to the page adds its scripts there, and its pictures as bytes (``data/….png``).
    """

    run: dict
    results: pd.DataFrame
    groups: list[Group]
    baseline_id: str | None
    baseline_results: pd.DataFrame | None  # the baseline run's results (normalised), None without one
    comparison: Comparison | None  # the tests against the baseline (filled in by `reports.site.build_page`)
    bench_files: list
    history: list[tuple[dict, pd.DataFrame]]
    subjects: dict
    fit_files: list
    store_root: Path
    alpha: float
    perf_rule: Rule = Rule()
    scripts: dict = field(default_factory=dict)

    def images(self, row, batches: bool = False) -> JobImages:
        """A result row's render and reference, with ``batches`` its batch means too (`reports.images.row_images`)."""
        return row_images(self.store_root, row, batches)
