"""The regressions section (every statistical test against the baseline) and its banner."""

from __future__ import annotations

from markupsafe import Markup

from reports.html.templates import render
from reports.regression import Comparison


def banner(comparison: Comparison | None, baseline: str | None) -> Markup:
    """One line at the top of the page: regressions found, none, or no baseline."""
    return render("banner.html", comparison=comparison, baseline=baseline)


def regressions_section(comparison: Comparison | None, baseline: str | None) -> Markup:
    """Significant changes first (red: worse, green: better), then every test made, folded."""
    significant = sorted((c for c in comparison.changes if c.significant), key=lambda c: (not c.regression, c.p)) \
        if comparison is not None else []
    return render("regressions.html", comparison=comparison, baseline=baseline, significant=significant)
