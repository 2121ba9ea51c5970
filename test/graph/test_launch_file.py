"""The ``ros2 launch`` file starts exactly the graph ``arm_launch`` starts.

``launch`` and ``launch_ros`` are not on PyPI, so ``ros2 launch`` cannot run here. What can be
tested is tested: the launch arguments translate into the options ``arm_launch`` parses from the
same choices, for every combination; and the launch file itself, executed against recording
stand-ins of the handful of ``launch`` classes it uses, turns those options into one
``launch_ros`` Node per node spec (package, executable, name, ROS arguments), each watched by an
exit handler that shuts the launch down when ``arm_sim`` ends and fails it on a non-zero exit.
"""
from __future__ import annotations

import ast
import itertools
import re
import sys
import types
from pathlib import Path

import pytest

from arm_graph.launch_arguments import PACKAGE, arguments, options_from_arguments
from arm_graph.launcher import GraphOptions, graph_nodes, parse_args

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / "launch" / "arm.launch.py"
SETUP = (ROOT / "setup.py").read_text()
MRAC_PARAMS = str(ROOT / "nn_controllers" / "config" / "mrac.yaml")
NO_BAG = "bags/never_recorded_by_the_launch_file_test"   # a bag folder that does not exist

# (launch arguments, the same choices as arm_launch options)
COMBINATIONS = [
    ({}, []),
    ({"scenario": "step", "controller": "mrac2", "supervisor": "rules", "bag": NO_BAG},
     ["--scenario", "step", "--controller", "mrac2", "--supervisor", "rules", "--bag", NO_BAG]),
    ({"controller": "computed_torque", "mode": "realtime", "duration": "1.5", "drop_late_events": "true"},
     ["--controller", "computed_torque", "--mode", "realtime", "--duration", "1.5", "--drop-late-events"]),
    ({"controller": "mrac1", "supervisor": "classifier", "control_period": "0.005", "bag": NO_BAG,
      "overwrite": "true"},
     ["--controller", "mrac1", "--supervisor", "classifier", "--control-period", "0.005", "--bag", NO_BAG,
      "--overwrite"]),
    ({"controller": "mrac3", "supervisor": "off", "params_file": MRAC_PARAMS, "scenario": "unknown_load"},
     ["--controller", "mrac3", "--supervisor", "off", "--params-file", MRAC_PARAMS, "--scenario", "unknown_load"]),
]


@pytest.mark.parametrize("launch_args, cli", COMBINATIONS)
def test_launch_arguments_give_the_options_and_nodes_arm_launch_starts(launch_args, cli):
    from_launch = options_from_arguments(launch_args)
    from_cli = GraphOptions.from_args(parse_args(cli))
    assert from_launch == from_cli
    assert graph_nodes(from_launch) == graph_nodes(from_cli)


def test_every_controller_and_supervisor_choice_matches_arm_launch():
    choices = {a.name: a.choices for a in arguments()}
    for controller, supervisor, mode in itertools.product(choices["controller"], choices["supervisor"],
                                                          choices["mode"]):
        cli = ["--controller", controller, "--mode", mode] + ([] if supervisor == "none" else ["--supervisor", supervisor])
        launch_args = {"controller": controller, "supervisor": supervisor, "mode": mode}
        assert graph_nodes(options_from_arguments(launch_args)) == graph_nodes(GraphOptions.from_args(parse_args(cli)))


def test_every_node_spec_names_the_console_script_of_its_module():
    specs = graph_nodes(GraphOptions(controller="mrac2", supervisor="rules", bag="b"))
    assert {s.executable for s in specs} == {"bag_recorder", "joint_controller", "supervisor", "arm_sim"}
    for s in specs:
        assert f'"{s.executable} = {s.module}:main"' in SETUP, s


@pytest.mark.parametrize("bad, why", [
    ({"supervisor": "maybe"}, r"supervisor:='maybe' is not one of none \| rules"),
    ({"controller": "nope"}, r"controller:='nope' is not one of"),
    ({"duration": "long"}, r"duration:='long' is not a number"),
    ({"duration": "nan"}, r"duration:='nan' must be a finite number"),
    ({"control_period": "0"}, r"control_period must be positive"),
    ({"overwrite": "yes"}, r"overwrite:='yes' is not one of true \| false"),
    ({"scenery": "step"}, r"unknown launch argument\(s\) scenery"),
])
def test_bad_launch_arguments_are_refused_naming_the_argument(bad, why):
    with pytest.raises(ValueError, match=why):
        options_from_arguments(bad)


# -- the launch file, run against recording stand-ins of launch / launch_ros ------------------
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Configuration(_Recorded):
    def perform(self, context):
        return context[self.args[0]]


def _stand_ins() -> dict[str, types.ModuleType]:
    names = {"launch": ["LaunchDescription"],
             "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "OpaqueFunction", "RegisterEventHandler"],
             "launch.event_handlers": ["OnProcessExit"], "launch.events": ["Shutdown"],
             "launch.substitutions": [], "launch_ros": [], "launch_ros.actions": ["Node"]}
    modules = {}
    for module, classes in names.items():
        m = types.ModuleType(module)
        for cls in classes:
            setattr(m, cls, type(cls, (_Recorded,), {}))
        modules[module] = m
    modules["launch.substitutions"].LaunchConfiguration = _Configuration
    return modules


@pytest.fixture
def launch_file(monkeypatch):
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {"__name__": "arm_launch_file"}
    exec(compile(LAUNCH_FILE.read_text(), str(LAUNCH_FILE), "exec"), namespace)
    return namespace


def _actions(launch_file, values):
    description = launch_file["generate_launch_description"]()
    (entities,) = description.args
    declared = [e for e in entities if type(e).__name__ == "DeclareLaunchArgument"]
    (opaque,) = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    context = {a.args[0]: a.kwargs["default_value"] for a in declared}
    context.update(values)
    return declared, opaque.kwargs["function"](context)


def test_the_launch_file_parses_and_imports_only_launch_and_this_package():
    tree = ast.parse(LAUNCH_FILE.read_text())
    imported = {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert imported == {"launch", "launch_ros", "arm_graph", "arm_interfaces"}


def test_the_launch_file_declares_every_argument_with_a_description(launch_file):
    declared, _ = _actions(launch_file, {})
    by_name = {d.args[0]: d.kwargs for d in declared}
    assert list(by_name) == [a.name for a in arguments()]
    for a in arguments():
        assert by_name[a.name]["default_value"] == a.default
        assert by_name[a.name]["description"].strip()


@pytest.mark.parametrize("launch_args, cli", COMBINATIONS)
def test_the_launch_file_starts_exactly_the_node_specs(launch_file, launch_args, cli):
    _, actions = _actions(launch_file, launch_args)
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    specs = graph_nodes(GraphOptions.from_args(parse_args(cli)))
    assert [n.kwargs for n in nodes] == [
        {"package": PACKAGE, "executable": s.executable, "name": s.name, "ros_arguments": s.ros_args,
         "output": "screen"} for s in specs]
    handlers = [a.args[0] for a in actions if type(a).__name__ == "RegisterEventHandler"]
    assert [h.kwargs["target_action"] for h in handlers] == nodes


def _exit(handler, returncode):
    return handler.kwargs["on_exit"](types.SimpleNamespace(returncode=returncode), None)


def test_the_launch_shuts_down_when_arm_sim_finishes_and_fails_on_a_node_error(launch_file):
    _, actions = _actions(launch_file, {"controller": "mrac2", "bag": "b"})
    handlers = {h.kwargs["target_action"].kwargs["name"]: h
                for h in (a.args[0] for a in actions if type(a).__name__ == "RegisterEventHandler")}
    # A controller dying before the simulator has finished fails the launch, naming it.
    with pytest.raises(RuntimeError, match=re.escape("/joint_2_controller exited with code 1 before arm_sim finished")):
        _exit(handlers["joint_2_controller"], 1)
    # arm_sim finishing: one Shutdown; the others then exiting cleanly add nothing.
    (emit,) = _exit(handlers["arm_sim"], 0)
    assert type(emit.kwargs["event"]).__name__ == "Shutdown"
    assert _exit(handlers["joint_1_controller"], 0) is None
    assert _exit(handlers["bag_recorder"], 0) is None
    # The recorder failing to close its bag after the run still fails the launch.
    with pytest.raises(RuntimeError, match=r"^/bag_recorder exited with code 1$"):
        _exit(handlers["bag_recorder"], 1)


def test_arm_sim_failing_fails_the_launch(launch_file):
    _, actions = _actions(launch_file, {})
    handlers = {h.kwargs["target_action"].kwargs["name"]: h
                for h in (a.args[0] for a in actions if type(a).__name__ == "RegisterEventHandler")}
    with pytest.raises(RuntimeError, match=r"^/arm_sim exited with code 1$"):
        _exit(handlers["arm_sim"], 1)


def test_setup_installs_the_launch_file():
    assert '(f"share/{PACKAGE}/launch", glob("launch/*.launch.py"))' in SETUP
    assert LAUNCH_FILE.name.endswith(".launch.py")


@pytest.mark.parametrize("bad, why", [
    ({"scenario": "no_such_scenario"}, "no_such_scenario"),
    ({"controller": "pid", "supervisor": "rules"}, "has no variant parameter"),
    ({"params_file": "/nonexistent/params.yaml"}, "/nonexistent/params.yaml"),
    ({"duration": "1.5"}, r"ends composite before grasp at 2.4 s, power_failure at 3 s; .* --drop-late-events"),
])
def test_the_launch_file_makes_arm_launchs_checks_before_any_node(launch_file, bad, why):
    with pytest.raises(ValueError, match=why):
        _actions(launch_file, bad)
