"""The report's one Jinja2 environment: templates under ``reports/templates/``, autoescaped.

``render("name.html", **context)`` returns a `markupsafe.Markup`, so a section's
HTML can be placed in another template without being escaped twice.
"""

from __future__ import annotations

import functools

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup


@functools.cache
def environment() -> Environment:
    return Environment(loader=PackageLoader("reports", "templates"), autoescape=select_autoescape(["html"]),
                       undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)


def render(name: str, **context) -> Markup:
    """Render the template `name` with `context`; every value is escaped unless it is Markup."""
    return Markup(environment().get_template(name).render(**context))
