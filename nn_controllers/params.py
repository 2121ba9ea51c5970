"""The controllers' parameter schema: :mod:`arm_interfaces.param_schema`, the one every node uses.

A law's config is a frozen dataclass whose fields are declared with :func:`param`; the
``joint_controller`` node declares its parameters from it and the engine builds the same
config from the same parameter file.
"""
from arm_interfaces.param_schema import ParamSpec, accepted_config, build_config, param, range_text, schema

__all__ = ["LAUNCHER_PARAMETERS", "ParamSpec", "ROS_NODE_PARAMETERS", "RUN_TIME_PARAMETERS", "accepted_config",
           "build_config", "param", "range_text", "schema"]

# What a controller node declares besides its law's schema (nn_controllers/controller_node.py's
# ControllerNodeParams). The launcher sets these on each node itself, after which a parameter file
# would override them (rcl applies the file after the command line's -p values): refused in a file.
LAUNCHER_PARAMETERS = ("joint", "controller", "control_period", "required_command_subscribers",
                       "required_status_subscribers", "required_status_text_subscribers",
                       "required_parameter_event_subscribers", "wait_for_supervisor")
# Set at run time with SetParameters (the sample a change takes effect at); not in a file.
RUN_TIME_PARAMETERS = ("apply_at_sample",)
# Every rclpy node's own, both bools; they do not change a law, so the in-process engine ignores
# them (but refuses another type, which stops a node as it starts).
ROS_NODE_PARAMETERS = ("use_sim_time", "start_type_description_service")
