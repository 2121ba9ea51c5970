"""A node's ROS parameters declared from its schema (:mod:`arm_interfaces.param_schema`).

:func:`declare` gives every field of a schema dataclass a ``ParameterDescriptor`` (the
description, the range as an integer or floating-point range, the choices as additional
constraints, the read-only flag) and returns the validated values; :func:`refusal` is the
on-set check: the reason a batch of changes is refused, or None. Nothing is stored by
either: a node commits an accepted change in its post-set callback (ros2/demos).
"""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from .param_schema import build_config, schema


def descriptor(spec) -> ParameterDescriptor:
    extra = {}
    if isinstance(spec.default, (bool, tuple, str)) or spec.low is None and spec.high is None:
        pass
    elif isinstance(spec.default, int):
        extra["integer_range"] = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    elif isinstance(spec.default, float):
        extra["floating_point_range"] = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high),
                                                            step=0.0)]
    constraints = f"one of {', '.join(map(str, spec.choices))}" if spec.choices else ""
    return ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                               additional_constraints=constraints, **extra)


def declare(node, config_type):
    """Declare ``config_type``'s parameters on ``node``; the config of their values (from the
    command line or a parameter file), ValueError with the reason if one is not acceptable."""
    specs = schema(config_type)
    for spec in specs:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        node.declare_parameter(spec.name, default, descriptor(spec))
    return build_config(config_type, {s.name: node.get_parameter(s.name).value for s in specs})


def refusal(node, config_type, params) -> str | None:
    """Why the changes ``params`` to ``config_type``'s parameters are refused (None: accepted);
    the other parameters of the batch are not its business."""
    names = {s.name for s in schema(config_type)}
    changed = {p.name: p.value for p in params if p.name in names}
    if not changed:
        return None
    values = {n: node.get_parameter(n).value for n in names}
    values.update(changed)
    try:
        build_config(config_type, values)
    except ValueError as exc:
        return str(exc)
    return None
