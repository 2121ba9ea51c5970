"""Reading ROS 2 ``--params-file`` YAML without ROS, for the in-process engine.

Same rules as rcl's parser for the parts this project uses: top-level keys are
node names (with or without the leading slash) or the wildcard ``/**``, each
holding ``ros__parameters``; nested mappings flatten to dotted names; a node's
own section overrides the wildcard.
"""
from __future__ import annotations

from importlib import resources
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


def node_parameters(path, node_name: str) -> dict:
    """The parameter values a node called ``node_name`` would get from the file."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a parameter file maps node names to ros__parameters")
    values = {}
    for key in ("/**", node_name.lstrip("/"), "/" + node_name.lstrip("/")):
        section = data.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"{path}: section {key!r} has no ros__parameters")
        values.update(_flatten(section["ros__parameters"] or {}))
    return values


def default_params_file(controller: str) -> Path:
    """The bundled parameter file of a controller type (``nn_controllers/config/<type>.yaml``)."""
    return Path(str(resources.files("nn_controllers") / "config" / f"{controller}.yaml"))
