"""One parameter schema for every node: the single source of truth of its parameters.

A node's parameters - a controller's law, the simulator's, the supervisor's - are the fields
of a frozen dataclass declared with :func:`param`: type from the default, range or choices,
description, read-only flag. The node declares its ROS parameters from it
(:mod:`arm_interfaces.node_params`: descriptors with ranges, on-set validation), the
in-process engine builds the same config from the same YAML parameter file, and
``docs/nodes.md`` lists it (``python -m arm_graph.nodes_doc``).

A list parameter has a tuple default (a dataclass default must be immutable); its elements
are numbers (each within the range) or strings (each among the choices); an empty default
takes its element type from the annotation (``tuple[str, ...]``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple | None = None
    annotation: str = ""       # the field's type as written, e.g. "tuple[str, ...]"

    def item_default(self):
        """A list parameter's element type, as a value: its first default, else from the annotation."""
        if self.default:
            return self.default[0]
        return "" if "str" in self.annotation else 0 if "int" in self.annotation else 0.0

    def check(self, value) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        d = self.default
        if isinstance(d, tuple):
            if not isinstance(value, (list, tuple)):
                return f"{self.name} must be a list, got {value!r}"
            item = ParamSpec(f"{self.name}[]", self.item_default(), "", self.low, self.high, choices=self.choices)
            for x in value:
                reason = item.check(float(x) if isinstance(item.default, float) and isinstance(x, int)
                                    and not isinstance(x, bool) else x)
                if reason:
                    return reason
            return None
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


@lru_cache(maxsize=None)
def schema(config_type) -> tuple[ParamSpec, ...]:
    """The parameters of a config dataclass, in declaration order (frozen specs of a class's own
    fields: built once per class and process; every controller's configuration reads it twice)."""
    out = []
    for f in dataclasses.fields(config_type):
        meta = f.metadata.get("param")
        if meta is not None:
            out.append(ParamSpec(name=f.name, default=f.default, annotation=str(f.type), **meta))
    return tuple(out)


def range_text(spec: ParamSpec) -> str:
    """The range column of a parameter table: the choices, ``[low, high]``, or nothing."""
    if spec.choices:
        return " \\| ".join(map(str, spec.choices))
    if spec.low is None and spec.high is None:
        return ""
    if isinstance(spec.default, int) and not isinstance(spec.default, bool):
        return f"[{int(spec.low)}, {int(spec.high)}]"
    return f"[{spec.low:g}, {spec.high:g}]"


def _coerce(spec: ParamSpec, value):
    """An int where a float is declared is that float (YAML and ROS write 2 for 2.0)."""
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(spec.default, tuple) and isinstance(value, (list, tuple)):
        floats = bool(spec.default) and isinstance(spec.default[0], float)
        return tuple(float(x) if floats and isinstance(x, int) and not isinstance(x, bool) else x for x in value)
    return value


def accepted_config(config_type, values: dict, base=None):
    """The config of values that have already passed :func:`build_config` (a node's on-set
    callback): assembled, not checked again, so a change is validated once."""
    specs = {s.name: s for s in schema(config_type)}
    clean = {name: _coerce(specs[name], value) for name, value in values.items()}
    return dataclasses.replace(base, **clean) if base is not None else config_type(**clean)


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
        value = _coerce(spec, value)
        reason = spec.check(value)
        if reason:
            raise ValueError(reason)
        clean[name] = value
    config = dataclasses.replace(base, **clean) if base is not None else config_type(**clean)
    validate = getattr(config, "validate", None)
    if validate is not None:
        validate()
    return config
