"""The report's one Jinja2 environment: templates under ``reports/templates/``, autoescaped.

``render("name.html", **context)`` returns a `markupsafe.Markup`, so a section's
HTML can be placed in another template without being escaped twice. Templates
see the filter ``fmt``, the functions ``value``, ``is_best``, ``isfinite`` and ``verdict_cell``
(`reports.html.format`) and the bias test's ``skewness_max``; None is written as nothing.
"""

from __future__ import annotations

import functools
import math

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from metrics.bias import SKEWNESS_MAX
from reports.html.format import fmt, is_best, value, verdict_cell


@functools.cache
def environment() -> Environment:
    env = Environment(loader=PackageLoader("reports", "templates"), autoescape=select_autoescape(["html", "svg"]),
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                      finalize=lambda v: "" if v is None else v)
    env.filters["fmt"] = fmt
    env.globals.update(value=value, is_best=is_best, isfinite=math.isfinite, skewness_max=SKEWNESS_MAX,
                       verdict_cell=verdict_cell)
    return env


def render(name: str, **context) -> Markup:
    """Render the template `name` with `context`; every value is escaped unless it is Markup."""
    return Markup(environment().get_template(name).render(**context))
