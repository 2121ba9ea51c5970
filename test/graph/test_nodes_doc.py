"""docs/nodes.md is the page generated from the nodes' parameter schemas (arm_graph.nodes_doc)."""
from __future__ import annotations

from arm_graph import nodes_doc
from arm_interfaces.param_schema import schema


def test_the_committed_page_is_the_generated_one(capsys):
    assert nodes_doc.main(["--check"]) == 0, capsys.readouterr().err + " (regenerate: python -m arm_graph.nodes_doc)"


def test_the_page_lists_every_parameter_of_every_node():
    text = nodes_doc.PAGE.read_text()
    for name, _, ref, _ in nodes_doc.NODES:
        assert f"## `{name}`" in text
        for spec in schema(nodes_doc._load(ref)):
            assert f"| `{spec.name}` |" in text, (name, spec.name)
