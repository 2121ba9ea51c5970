"""Reading ROS 2 ``--params-file`` YAML without ROS, for the in-process engine and the nodes.

Same rules as rcl's parser for the parts this project uses: top-level keys are
node names (with or without the leading slash) or the wildcard ``/**``, each
holding ``ros__parameters``; nested mappings flatten to dotted names; a node's
own section overrides the wildcard. Each package finds its own bundled files
(``nn_controllers.registry.default_params_file``, ``rule_supervisor.registry.default_params_file``).
"""
from __future__ import annotations

from pathlib import Path

import yaml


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


def read_params_file(path) -> dict:
    """The parsed file, checked as rcl would check it before any node starts.

    ValueError names the file and what is wrong: unreadable, not UTF-8, not
    YAML, not a mapping of node names to ``ros__parameters``, or a value rcl
    cannot load (null, a mapping of lists, a list of mixed types).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"parameter file {path}: not UTF-8 text") from None
    except OSError as exc:
        raise ValueError(f"parameter file {path}: cannot be read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"parameter file {path}: not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a parameter file maps node names to ros__parameters")
    for key, section in data.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"{path}: section {key!r} has no ros__parameters")
        params = section["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ValueError(f"{path}: {key}.ros__parameters must be a mapping of names to values")
        for name, value in _flatten(params).items():
            _check_value(path, f"{key}.{name}", value)
    return data


def node_parameters(path, node_name: str) -> dict:
    """The parameter values a node called ``node_name`` would get from the file."""
    data = read_params_file(path)
    values = {}
    for key in ("/**", node_name.lstrip("/"), "/" + node_name.lstrip("/")):
        section = data.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"{path}: section {key!r} has no ros__parameters")
        values.update(_flatten(section["ros__parameters"] or {}))
    return values
