"""Jinja2 templates shipped as the ``modelgen.templates`` package (the top-level ``templates/`` folder)."""
from __future__ import annotations

from functools import lru_cache
from importlib.resources import files
from typing import Any

import jinja2


class _PackageLoader(jinja2.BaseLoader):
    """Loads templates through importlib.resources, so wheels, zips and source trees all work."""

    def get_source(self, environment: jinja2.Environment, template: str):
        resource = files("modelgen.templates").joinpath(template)
        if not resource.is_file():
            raise jinja2.TemplateNotFound(template)
        return resource.read_text(encoding="utf-8"), None, lambda: True


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """The shared Jinja2 environment (no autoescape: the outputs are text, and HTML templates escape explicitly)."""
    return jinja2.Environment(loader=_PackageLoader(), keep_trailing_newline=True, trim_blocks=True,
                              lstrip_blocks=True, undefined=jinja2.StrictUndefined)


def render_template(template: str, **context: Any) -> str:
    """Render ``templates/<template>`` with ``context``."""
    return environment().get_template(template).render(**context)
