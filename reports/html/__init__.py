"""The report page's sections: each a function from data to HTML, rendered from a template in
``reports/templates/`` (`reports.html.templates.render`, autoescaped: text from files, the store
or git is never markup)."""

from __future__ import annotations

from markupsafe import Markup

from reports.html.templates import render


def missing(what: str) -> Markup:
    """The line a section shows when its data is not in this run."""
    return render("missing.html", text=what)
