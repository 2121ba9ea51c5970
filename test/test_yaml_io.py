"""The one YAML/JSON reader (arm_interfaces/yaml_io.py) and the tools that read through it (issue 19)."""
from __future__ import annotations

import pytest
import yaml

from arm_interfaces import yaml_io
from arm_interfaces.yaml_io import InputError, load_json, load_json_text, load_yaml, load_yaml_text

# The 856-byte kind of document of the issue: nine levels of nine aliases, 9^9 values expanded.
BOMB = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))


def test_duplicate_yaml_key_names_the_key_and_both_lines(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("joint_1_controller:\n  ros__parameters:\n    kp: 1.0\n    kd: 2.0\n    kp: 3.0\n")
    with pytest.raises(InputError) as e:
        load_yaml(f, "parameter file")
    msg = str(e.value)
    assert "'kp'" in msg and f"{f}:5" in msg and f"{f}:3" in msg and "\n" not in msg


def test_duplicate_json_key_names_the_key_and_both_lines(tmp_path):
    f = tmp_path / "w.json"
    f.write_text('{"joints": {"joint_1": 1,\n "joint_1": 2}, "x": [{"a": 1}, {"a": 2}]}')
    with pytest.raises(InputError) as e:
        load_json(f, "weights file")
    assert "'joint_1'" in str(e.value) and f"{f}:2" in str(e.value) and f"{f}:1" in str(e.value)
    # the same key in two objects is no duplicate
    assert load_json_text('[{"a": 1}, {"a": 2}]') == [{"a": 1}, {"a": 2}]


def test_merge_keys_may_be_overridden():
    assert load_yaml_text("base: &b {x: 1, y: 2}\nrun:\n  <<: *b\n  x: 3\n")["run"] == {"x": 3, "y": 2}


def test_alias_bomb_is_refused_before_anything_is_built(monkeypatch):
    assert len(BOMB) < 900
    built = []
    real = yaml_io._Loader.construct_document
    monkeypatch.setattr(yaml_io._Loader, "construct_document",
                        lambda self, node: built.append(node) or real(self, node))
    with pytest.raises(InputError, match="aliases"):
        load_yaml_text(BOMB, "bomb.yaml")
    assert built == []   # refused on the composed graph, no Python object made
    # a few aliases are fine
    assert load_yaml_text("a: &a [1, 2]\nb: *a\n") == {"a": [1, 2], "b": [1, 2]}


def test_recursive_alias_is_refused():
    with pytest.raises(InputError):
        load_yaml_text("a: &a [*a]\n")


def test_size_bound_is_checked_before_reading(tmp_path, monkeypatch):
    f = tmp_path / "big.yaml"
    f.write_text("/**:\n  ros__parameters:\n" + "".join(f"    p{i}: {i}\n" for i in range(200)))
    monkeypatch.setattr(yaml_io, "MAX_YAML_BYTES", 1000)
    parsed = []
    monkeypatch.setattr(yaml_io, "load_yaml_text", lambda *a: parsed.append(a))
    with pytest.raises(InputError, match="bytes"):
        yaml_io.load_yaml(f, "parameter file")
    assert parsed == []


def test_not_utf8_is_one_line_naming_the_file(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(InputError) as e:
        load_yaml(f, "sweep spec")
    assert str(e.value).startswith(f"sweep spec {f}: not UTF-8")


def test_deep_nesting_is_refused():
    with pytest.raises(InputError):
        load_json_text("[" * 100000 + "]" * 100000)
    with pytest.raises(InputError):
        load_yaml_text("[" * 20000 + "]" * 20000)


def test_same_values_as_safe_load():
    text = "a: 1\nb: [1.5, true, 'x']\nc: {d: null}\n"
    assert load_yaml_text(text) == yaml.safe_load(text)


@pytest.mark.parametrize("kind", ["yaml", "json"])
def test_a_text_is_parsed_once_and_every_caller_gets_its_own_copy(tmp_path, monkeypatch, kind):
    """A sweep loads the same files every run: the second load of the same text is not parsed again,
    changing what one load returned does not change the next, and an edited file is parsed anew."""
    parse = {"yaml": "_parse_yaml", "json": "_parse_json"}[kind]
    load = {"yaml": load_yaml, "json": load_json}[kind]
    calls = []
    real = getattr(yaml_io, parse)
    monkeypatch.setattr(yaml_io, parse, lambda text, source: calls.append(source) or real(text, source))
    monkeypatch.setattr(yaml_io, "_documents", {})
    f = tmp_path / f"doc.{kind}"
    f.write_text('{"a": [1.5, -0.0, {"b": "x"}], "c": 1.0e-300}')
    first = load(f, "file")
    first["a"][2]["b"] = "changed"
    second = load(f, "file")
    assert second == {"a": [1.5, -0.0, {"b": "x"}], "c": 1.0e-300} and len(calls) == 1
    assert second is not first and second["a"] is not first["a"]
    f.write_text('{"a": 2}')
    assert load(f, "file") == {"a": 2} and len(calls) == 2


def test_a_refused_text_is_refused_every_time_with_its_file_named(tmp_path):
    for name in ("one.yaml", "two.yaml"):
        f = tmp_path / name
        f.write_text("a: 1\na: 2\n")
        for _ in range(2):
            with pytest.raises(InputError, match=name):
                load_yaml(f, "file")
