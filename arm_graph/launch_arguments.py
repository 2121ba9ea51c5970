"""The launch arguments of ``launch/arm.launch.py`` and their translation into :class:`GraphOptions`.

``ros2 launch nn_arm_control arm.launch.py scenario:=step controller:=mrac2 supervisor:=rules
bag:=bags/run1`` starts the graph that ``arm_launch --scenario step --controller mrac2
--supervisor rules --bag bags/run1`` starts: both go through
:func:`arm_graph.launcher.graph_nodes`. This module has no import of ``launch`` (not on
PyPI), so the translation is tested here without a ROS install; the launch file is the thin
adapter from the node specs to ``launch_ros.actions.Node``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from .launcher import GraphOptions

PACKAGE = "nn_arm_control"
SUPERVISORS = ("none", "rules", "classifier", "off")
MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class LaunchArgument:
    name: str
    default: str
    description: str
    choices: tuple[str, ...] | None = None


def arguments() -> tuple[LaunchArgument, ...]:
    """Every launch argument, with the default ``arm_launch`` has for the same option."""
    from nn_controllers.registry import controller_names

    d = GraphOptions()
    return (
        LaunchArgument("scenario", d.scenario, "bundled scenario name or path to a scenario YAML"),
        LaunchArgument("controller", d.controller, "control law (a registered controller type)",
                       tuple(controller_names())),
        LaunchArgument("supervisor", "none", "supervisor node that picks each MRAC joint's variant "
                       "(none: no supervisor)", SUPERVISORS),
        LaunchArgument("mode", d.mode, "lockstep: as fast as the graph allows, reproducible; "
                       "realtime: a wall-clock timer at the control period", MODES),
        LaunchArgument("duration", "0.0", "run length (s); 0 = the scenario's own"),
        LaunchArgument("drop_late_events", "false", "let duration end the scenario before some of its "
                       "events (refused otherwise; true | false)", ("true", "false")),
        LaunchArgument("bag", "", "record the run into this bag folder (empty: no recording)"),
        LaunchArgument("overwrite", "false", "replace an existing bag folder (true | false)", ("true", "false")),
        LaunchArgument("compress", d.compress, "MCAP chunk compression of the bag (none | zstd)", ("none", "zstd")),
        LaunchArgument("use_sim_time", "auto", "log the bag at simulated time (auto: in lockstep only)",
                       ("auto", "true", "false")),
        LaunchArgument("params_file", "", "controller parameter file, ROS 2 --params-file format "
                       "(empty: the controller type's bundled file)"),
        LaunchArgument("control_period", str(d.control_period), "sampling period T (s)"),
    )


def _number(values: Mapping[str, str], name: str) -> float:
    try:
        x = float(values[name])
    except ValueError:
        raise ValueError(f"launch argument {name}:={values[name]!r} is not a number") from None
    if not math.isfinite(x) or x < 0:
        raise ValueError(f"launch argument {name}:={values[name]!r} must be a finite number >= 0")
    return x


def options_from_arguments(values: Mapping[str, str]) -> GraphOptions:
    """The graph options of launch-argument strings (missing ones take their defaults);
    ValueError names the argument that is wrong."""
    specs = {a.name: a for a in arguments()}
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ValueError(f"unknown launch argument(s) {', '.join(unknown)}; known: {', '.join(specs)}")
    v = {name: values.get(name, a.default) for name, a in specs.items()}
    for name, a in specs.items():
        if a.choices is not None and v[name] not in a.choices:
            raise ValueError(f"launch argument {name}:={v[name]!r} is not one of {' | '.join(a.choices)}")
    duration = _number(v, "duration")
    period = _number(v, "control_period")
    if period == 0:
        raise ValueError("launch argument control_period must be positive")
    return GraphOptions(scenario=v["scenario"], controller=v["controller"],
                        supervisor=None if v["supervisor"] == "none" else v["supervisor"],
                        mode=v["mode"], duration=duration or None,
                        drop_late_events=v["drop_late_events"] == "true", bag=v["bag"] or None,
                        overwrite=v["overwrite"] == "true", params_file=v["params_file"] or None,
                        control_period=period, compress=v["compress"],
                        use_sim_time=None if v["use_sim_time"] == "auto" else v["use_sim_time"] == "true")
