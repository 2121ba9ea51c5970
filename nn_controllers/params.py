"""The controllers' parameter schema: :mod:`arm_interfaces.param_schema`, the one every node uses.

A law's config is a frozen dataclass whose fields are declared with :func:`param`; the
``joint_controller`` node declares its parameters from it and the engine builds the same
config from the same parameter file.
"""
from arm_interfaces.param_schema import ParamSpec, accepted_config, build_config, param, range_text, schema

__all__ = ["ParamSpec", "accepted_config", "build_config", "param", "range_text", "schema"]
