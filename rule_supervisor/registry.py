"""Supervisor types by name, and building one as the ``supervisor`` node would be configured.

``build_supervisor(name, joint_names, period, params_file)`` reads the node
``supervisor``'s section of a ROS 2 ``--params-file`` (default: the bundled
``rule_supervisor/config/supervisor.yaml``) with
:func:`arm_interfaces.param_file.node_parameters` and hands the flat values
(``joint_1.y0``, ..., ``mode``) to the class's ``from_parameters(joint_names,
period, values)``, the constructor every registered supervisor provides.
``name=None`` takes the file's ``mode``.
"""
from __future__ import annotations

import importlib
from importlib import resources
from pathlib import Path

from arm_interfaces.param_file import node_parameters

from .base import Supervisor

NODE_NAME = "supervisor"
# name -> "module:Class", imported when first asked for (a classifier needs more than numpy).
_TYPES = {
    "rules": "rule_supervisor.rules:RuleBase",
    "classifier": "rule_supervisor.classifier:ClassifierSupervisor",
}
_LOADED: dict[str, type[Supervisor]] = {}


def register(cls: type[Supervisor]) -> type[Supervisor]:
    """Class decorator: make a supervisor findable by ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.name in _LOADED and _LOADED[cls.name] is not cls:
        raise ValueError(f"supervisor type {cls.name!r} registered twice")
    _LOADED[cls.name] = cls
    return cls


def supervisor_names() -> list[str]:
    return sorted(set(_TYPES) | set(_LOADED))


def supervisor_type(name: str) -> type[Supervisor]:
    """The class registered as ``name``; ValueError lists the known ones."""
    if name not in _LOADED:
        if name not in _TYPES:
            raise ValueError(f"unknown supervisor {name!r}; known: {', '.join(supervisor_names())}")
        module, _, attr = _TYPES[name].partition(":")
        _LOADED[name] = getattr(importlib.import_module(module), attr)
    return _LOADED[name]


def units_read_state() -> bool:
    """Whether any decision unit a supervisor node can run (every registered one: its ``mode`` may
    change during a run) reads the plant's state (:attr:`Supervisor.reads_state`); the node takes
    /joint_states, and the launcher counts it among that topic's subscribers, only then."""
    return any(supervisor_type(name).reads_state for name in supervisor_names())


def default_params_file() -> Path:
    """The bundled parameter file of the ``supervisor`` node."""
    return Path(str(resources.files("rule_supervisor") / "config" / "supervisor.yaml"))


def build_supervisor(name: str | None, joint_names, period: float, params_file=None,
                     overrides: dict | None = None) -> Supervisor:
    """The supervisor ``name`` for these joints, configured from ``params_file`` (None: bundled),
    with ``overrides`` (flat names, e.g. ``selection`` or ``joint_1.acc_jump``) on top."""
    path = default_params_file() if params_file is None else Path(params_file)
    if not path.is_file():
        raise ValueError(f"supervisor parameter file {path} not found")
    values = dict(node_parameters(path, NODE_NAME), **(overrides or {}))
    if name is None:
        name = values.get("mode", "rules")
    cls = supervisor_type(name)
    try:
        return cls.from_parameters(tuple(joint_names), period, values)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
