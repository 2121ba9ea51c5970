"""A node's ROS parameters declared from its schema (:mod:`arm_interfaces.param_schema`).

:func:`declare` gives every field of a schema dataclass a ``ParameterDescriptor`` (the
description, the range as an integer or floating-point range, the choices as additional
constraints, the read-only flag) and returns the validated values; :func:`refusal` is the
on-set check: the reason a batch of changes is refused, or None. Nothing is stored by
either: a node commits an accepted change in its post-set callback (ros2/demos).
"""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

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
    # An empty list parameter that nobody set has no value in rclpy (get_parameter would raise):
    # it is its empty default.
    values = {s.name: node.declare_parameter(s.name, _declared(s), descriptor(s)).value for s in schema(config_type)}
    return build_config(config_type, {n: () if v is None else v for n, v in values.items()})


def _declared(spec):
    """What to declare: the default (a list for a tuple), or the array type of an empty default
    (rclpy would take an empty list for a byte array)."""
    if spec.default == ():
        item = spec.item_default()
        return (Parameter.Type.STRING_ARRAY if isinstance(item, str) else Parameter.Type.INTEGER_ARRAY
                if isinstance(item, int) else Parameter.Type.DOUBLE_ARRAY)
    return list(spec.default) if isinstance(spec.default, tuple) else spec.default


def refusal(node, config_type, params) -> str | None:
    """Why the changes ``params`` to ``config_type``'s parameters are refused (None: accepted);
    the other parameters of the batch are not its business."""
    names = {s.name for s in schema(config_type)}
    changed = {p.name: p.value for p in params if p.name in names}
    if not changed:
        return None
    values = {n: _value(node, n) for n in names}
    values.update(changed)
    values = {n: () if v is None else v for n, v in values.items()}
    try:
        build_config(config_type, values)
    except ValueError as exc:
        return str(exc)
    return None


def _value(node, name: str):
    """The parameter's value; None for a list parameter that was declared without one."""
    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None
