"""Markdown tables of every registered controller's parameters, from their schemas.

``python -m nn_controllers.params_doc`` prints what the README's controller
section shows; a test checks the README lists every parameter. docs/nodes.md holds
them too, with every other node's (``python -m arm_graph.nodes_doc``).
"""
from __future__ import annotations

from .registry import controller_names, controller_type
from .params import range_text, schema


def _alias_line(cls) -> str | None:
    """A registered subclass that only changes defaults is shown as a line, not a table."""
    parent = cls.__mro__[1]
    if getattr(parent, "name", None) not in controller_names() or parent.name == cls.name:
        return None
    mine, theirs = schema(cls.config_type), schema(parent.config_type)
    if [s.name for s in mine] != [s.name for s in theirs]:
        return None
    diff = [f"`{a.name}` = {a.default!r}" for a, b in zip(mine, theirs) if a.default != b.default]
    return f"**`{cls.name}`**: `{parent.name}` with " + ", ".join(diff) + " by default"


def controller_table(name: str) -> str:
    cls = controller_type(name)
    alias = _alias_line(cls)
    if alias:
        return alias
    kind = "centralized (one node, `joint:=all`)" if cls.centralized else "decentralized (one node per joint)"
    rows = [f"**`{name}`**: {kind}", "", "| parameter | default | range | meaning |", "|---|---|---|---|"]
    for spec in schema(cls.config_type):
        rows.append(f"| `{spec.name}` | {spec.default!r} | {range_text(spec)} | {spec.description} |")
    return "\n".join(rows)


def main() -> None:
    print("\n\n".join(controller_table(n) for n in controller_names()))


if __name__ == "__main__":
    main()
