"""The one markdown-table helper of the study pages."""
from __future__ import annotations


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A pipe table: the header, a ``|---|`` rule, one line per row (cells through ``str``); no final newline."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)
