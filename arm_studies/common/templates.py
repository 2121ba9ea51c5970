"""Report pages from Jinja2 templates: the prose in ``report.md.j2`` beside each study, the
hand-written "why it differs" text in ``why_it_differs.md`` beside it (``{% include %}``)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import jinja2


@lru_cache(maxsize=16)
def environment(folder: str) -> jinja2.Environment:
    """Templates of ``folder``: an undefined name is an error; a block tag's line leaves no blank line."""
    return jinja2.Environment(loader=jinja2.FileSystemLoader(folder), undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True,
                              autoescape=False)


def render(package_file: str, template: str = "report.md.j2", filters: dict | None = None, **context) -> str:
    """Render ``template`` of the folder of ``package_file`` (a study's ``__file__``) with ``context``;
    ``filters``: the study's own formatting filters (``{{ x|mm }}``)."""
    env = environment(str(Path(package_file).resolve().parent))
    if filters:
        env = env.overlay()
        env.filters.update(filters)
    return env.get_template(template).render(**context)
