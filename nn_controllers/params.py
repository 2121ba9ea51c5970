"""One parameter schema per controller type: the single source of truth.

A controller's config is a frozen dataclass whose fields are declared with
:func:`param`: type from the default, range, description. The ROS node declares
its parameters from it (descriptors with ranges), the in-process engine builds
the same config from the same YAML parameter file, and the README lists it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


# What a controller node declares besides its law's schema (nn_controllers/controller_node.py).
# The launcher sets these on each node itself, after which a parameter file would override
# them (rcl applies the file after the command line's -p values): refused in a file.
LAUNCHER_PARAMETERS = ("joint", "controller", "control_period", "required_command_subscribers",
                       "required_status_subscribers", "required_parameter_event_subscribers")
# Set at run time with SetParameters (the sample a change takes effect at); not in a file.
RUN_TIME_PARAMETERS = ("apply_at_sample",)
# Every rclpy node's own; they do not change a law, so the in-process engine ignores them.
ROS_NODE_PARAMETERS = ("use_sim_time", "start_type_description_service")


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple | None = None

    def check(self, value) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        d = self.default
        if isinstance(d, bool):
            if not isinstance(value, bool):
                return f"{self.name} must be true or false, got {value!r}"
            return None
        if isinstance(d, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{self.name} must be a number, got {value!r}"
            if isinstance(d, int) and not isinstance(value, int):
                return f"{self.name} must be an integer, got {value!r}"
            if not math.isfinite(value):
                return f"{self.name} must be finite, got {value!r}"
            if self.low is not None and value < self.low:
                return f"{self.name} = {value!r} is below its minimum {self.low}"
            if self.high is not None and value > self.high:
                return f"{self.name} = {value!r} is above its maximum {self.high}"
        if isinstance(d, str) and not isinstance(value, str):
            return f"{self.name} must be a string, got {value!r}"
        if self.choices is not None and value not in self.choices:
            return f"{self.name} must be one of {', '.join(map(str, self.choices))}; got {value!r}"
        return None


def param(default, description, low=None, high=None, read_only=False, choices=None):
    """A dataclass field that is also a declared parameter."""
    spec = dict(description=description, low=low, high=high, read_only=read_only, choices=choices)
    return dataclasses.field(default=default, metadata={"param": spec})


def schema(config_type) -> tuple[ParamSpec, ...]:
    """The parameters of a config dataclass, in declaration order."""
    out = []
    for f in dataclasses.fields(config_type):
        meta = f.metadata.get("param")
        if meta is not None:
            out.append(ParamSpec(name=f.name, default=f.default, **meta))
    return tuple(out)


def build_config(config_type, values: dict, base=None):
    """A validated config from parameter values; unknown names and bad values raise ValueError."""
    specs = {s.name: s for s in schema(config_type)}
    unknown = set(values) - set(specs)
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)} for {config_type.__name__}; "
                         f"known: {sorted(specs)}")
    clean = {}
    for name, value in values.items():
        spec = specs[name]
        if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        reason = spec.check(value)
        if reason:
            raise ValueError(reason)
        clean[name] = value
    config = dataclasses.replace(base, **clean) if base is not None else config_type(**clean)
    validate = getattr(config, "validate", None)
    if validate is not None:
        validate()
    return config
