r"""Reading ROS 2 ``--params-file`` YAML without ROS, for the in-process engine.

The same file must mean the same thing in process and on the graph (issue
19), so sections resolve by rcl's own rules, measured against rclpy (the probe
in test/control/test_params.py): a top-level key is a node's full name, with
or without the leading slash (``joint_1_controller``, ``/joint_1_controller``),
where a ``*`` token matches one name token and ``**`` any number of them
(``/*``, ``/**``, ``/**/joint_1_controller``). rcl turns the key into a regular
expression (``/*`` becomes ``(/\w+)``) that must match the node's whole name.
Every section that matches applies, in the order of the file, a later one
overriding an earlier one, except ``/**``: the launcher's own ``-p`` values
come first on the command line, which makes ``/**`` rcl's first entry, so a
node's own section overrides ``/**`` wherever it stands. Nested mappings under
``ros__parameters`` flatten to dotted names.

Refused up front, naming the file and the section: a key rcl refuses (a name
token with other characters than letters, digits and ``_``, so no glob such
as ``joint_*_controller``: rcl stops the node for it), and nested namespace
sections (rcl would read ``ns: {node: ...}`` as the node ``/ns/node``; write the
full name as one key). The text is read through :mod:`arm_interfaces.yaml_io`
(duplicate keys, aliases, size) and parsed once per content: the up-front
checks and every node's build share one parse. Each package finds its own bundled
files (``nn_controllers.registry.default_params_file``, ``rule_supervisor.registry.default_params_file``).
"""
from __future__ import annotations

import hashlib
import re
from pathlib import Path

from arm_interfaces.yaml_io import load_yaml_text, read_text

WILDCARD = "/**"
_TOKEN = re.compile(r"[A-Za-z0-9_]+|\*|\*\*", re.ASCII)
_PARSED: dict[str, dict] = {}   # sha-256 of the text -> the checked file


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _scalar_kind(value):
    if isinstance(value, bool):
        return bool
    if isinstance(value, (int, float)):
        return float if isinstance(value, float) else int
    if isinstance(value, str):
        return str
    return None


def _check_value(path, name: str, value) -> None:
    # What rcl_yaml_param_parser accepts: a scalar, or a non-empty list of one scalar type.
    if isinstance(value, list):
        kinds = {_scalar_kind(v) for v in value}
        if not value or None in kinds or len(kinds) != 1:
            raise ValueError(f"{path}: parameter {name}: a list must hold values of one type "
                             f"(numbers, booleans or strings), got {value!r}")
    elif _scalar_kind(value) is None:
        raise ValueError(f"{path}: parameter {name}: {value!r} is not a number, boolean, string or list")


def section_pattern(path, key) -> re.Pattern:
    """The compiled rcl match of section ``key``; ValueError (naming file and section) for a
    key rcl would refuse."""
    name = str(key) if str(key).startswith("/") else "/" + str(key)
    tokens = name[1:].split("/")
    if not isinstance(key, str) or not all(_TOKEN.fullmatch(t) for t in tokens):
        raise ValueError(f"parameter file {path}: section {key!r}: rcl accepts only node names made of "
                         "letters, digits and '_', and the whole-token wildcards '*' (one name) and '**' "
                         "(any names), e.g. '/**', '/*' or 'joint_1_controller'; a glob such as "
                         "'joint_*_controller' stops the node")
    return re.compile(name.replace("/*", r"(/\w+)"), re.ASCII)


def read_params_file(path) -> dict:
    """The parsed file, checked as rcl would check it before any node starts.

    ValueError names the file and what is wrong: unreadable, too big, not UTF-8,
    not YAML, a key given twice, not a mapping of node names to
    ``ros__parameters``, a section name rcl refuses, or a value rcl cannot load
    (null, a mapping of lists, a list of mixed types).
    """
    path = Path(path)
    text = read_text(path, "parameter file")
    digest = hashlib.sha256(text.encode()).hexdigest()
    if digest in _PARSED:
        return _PARSED[digest]
    data = load_yaml_text(text, f"parameter file {path}") or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a parameter file maps node names to ros__parameters")
    for key, section in data.items():
        section_pattern(path, key)
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"{path}: section {key!r} has no ros__parameters (a namespace section such as "
                             "'ns: {node: ...}' is not read here: write the node's full name, '/ns/node')")
        params = section["ros__parameters"]
        if params is None:   # rcl: "Cannot have a value before ros__parameters": the node would not start
            raise ValueError(f"{path}: section {key!r}: ros__parameters is empty (null), which rcl refuses; "
                             "give it names and values, or {}")
        if not isinstance(params, dict):
            raise ValueError(f"{path}: {key}.ros__parameters must be a mapping of names to values")
        for name, value in _flatten(params).items():
            _check_value(path, f"{key}.{name}", value)
    if len(_PARSED) > 16:
        _PARSED.clear()
    _PARSED[digest] = data
    return data


def matching_sections(path, node_name: str) -> list[str]:
    """The sections of the file that apply to the node ``node_name``, in the order rcl applies them."""
    data = read_params_file(path)
    fqn = "/" + node_name.lstrip("/")
    keys = [k for k in data if k == WILDCARD] + [k for k in data if k != WILDCARD]
    return [k for k in keys if section_pattern(path, k).fullmatch(fqn)]


def node_parameter_sources(path, node_name: str) -> dict:
    """``{name: (value, section)}``: what the node ``node_name`` gets from the file, and the
    section it gets it from."""
    data = read_params_file(path)
    out = {}
    for key in matching_sections(path, node_name):
        for name, value in _flatten(data[key]["ros__parameters"] or {}).items():
            out[name] = (value, key)
    return out


def node_parameters(path, node_name: str) -> dict:
    """The parameter values a node called ``node_name`` would get from the file."""
    return {name: value for name, (value, _) in node_parameter_sources(path, node_name).items()}

