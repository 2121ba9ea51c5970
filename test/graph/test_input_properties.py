"""Property-based (issue 19): any parameter file and any sweep spec is either accepted and
runnable, or refused with one line (a ValueError; SpecError is one), never another exception.

Files are generated around valid ones - sections named as rcl allows and as it does not
(globs, namespaces, other nodes), parameter names the controller has, misspelt ones and
ones the launcher sets, values of every type, repeated keys and aliases in the text - and
written to disk, so the one loader is exercised too. Accepted parameter files run a few
samples in process; accepted sweep specs run their first run. Bounded (``max_examples``).
"""
from __future__ import annotations

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from arm_graph.run_checks import check_run
from arm_graph.sweep import execute
from arm_graph.sweep_spec import MAX_RUNS, parse_spec
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.dh import ARM_JOINTS

SECTIONS = ["/**", "/*", "**", "joint_1_controller", "/joint_2_controller", "/**/joint_3_controller",
            "joint_*_controller", "ns/joint_1_controller", "arm_sim", "a-b", "", "/", "//x"]
NAMES = ["kp", "kd", "ki", "integral_limit", "kpp", "joint", "controller", "control_period", "use_sim_time",
         "apply_at_sample", "nested.kp"]
scalars = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.booleans(),
                    st.none(), st.text(max_size=6), st.sampled_from([0.0, 1.0, 100.0, 1e300, -1.0]))
values = st.one_of(scalars, st.lists(scalars, max_size=3))


@st.composite
def parameter_texts(draw):
    lines = []
    for section in draw(st.lists(st.sampled_from(SECTIONS), min_size=1, max_size=3)):
        lines.append(f"{yaml.safe_dump(section).strip().removesuffix('...').strip()}:")
        lines.append("  ros__parameters:")
        for name in draw(st.lists(st.sampled_from(NAMES), max_size=4)):   # may repeat: a duplicate key
            lines.append(f"    {name}: {yaml.safe_dump(draw(values), default_flow_style=True).strip()}"
                         .replace("\n...", ""))
    text = "\n".join(lines) + "\n"
    if draw(st.booleans()):
        text = draw(st.sampled_from(["x: &a [1, 2]\ny: *a\n", "\xff\xfe", "- a list\n", "[1, 2\n", ""])) + text
    return text


@settings(max_examples=80, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow,
                                                                                  HealthCheck.function_scoped_fixture])
@given(text=parameter_texts())
def test_a_parameter_file_runs_or_is_refused_with_one_line(tmp_path, text):
    path = tmp_path / "params.yaml"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape") if "\xff" not in text
                     else b"\xff\xfe" + text[2:].encode())
    try:
        plan = check_run(["step"], ["pid"], control_period=0.01, duration=0.03, params_file=path)
    except ValueError as exc:
        assert str(path) in str(exc), exc   # names the file
        return
    controllers = build_controllers("pid", ARM_JOINTS, 0.01, path)
    log = run_closed_loop(plan.scenarios[0], controllers, plan.plant)
    assert log.status == "finished"


AXES = ["pid.kp", "pid.kd", "mrac.forgetting", "mrac2.forgetting", "plant.friction", "plant.sensor_noise",
        "plant.integration_step", "duration", "scenario", "controller", "pid.kpp"]
axis_values = st.one_of(
    st.lists(scalars, min_size=0, max_size=3),
    st.builds(lambda n, a, b: {"grid": {"start": a, "stop": b, "num": n}},
              st.one_of(st.integers(-1, 4), st.sampled_from([10**9, 10**12])), scalars, scalars),
    st.builds(lambda n, s: {"random": {"count": n, "low": 0.0, "high": 1.0, "seed": s}},
              st.one_of(st.integers(0, 3), st.just(10**9)), st.integers(-1, 5)),
    scalars)


@st.composite
def sweep_specs(draw):
    spec = {"sweep": draw(st.sampled_from([1, 1, 1, 2, "1"])),
            "base": {"scenario": draw(st.sampled_from(["step", "step", "no_such", 3])),
                     "controller": draw(st.sampled_from(["pid", "mrac2", "nope"])), "duration": 0.03},
            "axes": {k: draw(axis_values) for k in draw(st.lists(st.sampled_from(AXES), max_size=3, unique=True))}}
    if draw(st.booleans()):
        spec["repeats"] = draw(st.one_of(st.integers(-1, 3), st.just(10**9), scalars))
    return spec


BASE = {"scenario": "step", "controller": "mrac2", "duration": 0.03}


@settings(max_examples=80, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=sweep_specs())
# The cases of issue 19, each once: 10^9 runs from one axis (a MemoryError, or a hang in
# expanding them), 10^9 repeats, and two axes that set one parameter (rows labelled 0.9,
# 0.95 and 0.99 all ran 0.98).
@example(spec={"sweep": 1, "base": BASE, "axes": {"mrac.forgetting": {"grid": {"start": 0.9, "stop": 1.0,
                                                                                "num": 10**9}}}})
@example(spec={"sweep": 1, "base": {**BASE, "plant": {"sensor_noise": 1e-4}}, "axes": {"mrac.forgetting": [0.9]},
               "repeats": 10**9})
@example(spec={"sweep": 1, "base": BASE, "axes": {"mrac.forgetting": [0.9, 0.95, 0.99], "mrac2.forgetting": [0.98]}})
# An empty axis beside a huge one: the product is 0, and the huge axis was made in memory
# (a MemoryError here; at 10^9 values the out-of-memory killer took a whole test run).
@example(spec={"sweep": 1, "base": BASE, "axes": {"mrac.forgetting": {"grid": {"start": 0.9, "stop": 1.0, "num": 10**12}},
                                                  "pid.kp": []}})
def test_a_sweep_spec_runs_or_is_refused_with_one_line(spec):
    """Accepted: a bounded number of runs, each run with the value its row is labelled with
    for every controller parameter axis, and its first run runs."""
    try:
        sweep = parse_spec(spec)
    except ValueError as exc:   # SpecError
        assert str(exc).strip()
        return
    assert 1 <= len(sweep.runs) <= MAX_RUNS
    for run in sweep.runs[:4]:
        config = build_controllers(run.controller, ARM_JOINTS, 0.01, run.params_file, dict(run.params))[0].config
        for key, value in run.labels:
            head, _, name = key.partition(".")
            if name and head != "plant":
                assert getattr(config, name) == value, (run.labels, key, getattr(config, name))
    result = execute(sweep.runs[0])
    assert result.status in ("finished", "error", "diverged", "stopped"), result


# ROS's own node parameters, which rcl hands every node and no controller law reads.
ROS_NODE_PARAMETERS = {"use_sim_time"}


def rcl_overrides(path, node_name: str):
    """What rcl itself hands a node called ``node_name`` started with ``--params-file path`` (as
    the launcher starts it), or None if rcl refuses the file (the node would not start)."""
    import rclpy
    from rclpy.exceptions import InvalidNodeNameException
    from rclpy.node import Node

    from ros_harness import fresh_domain

    ctx = rclpy.Context()
    try:
        rclpy.init(args=["probe", "--ros-args", "--params-file", str(path)], context=ctx, domain_id=fresh_domain())
    except (rclpy._rclpy_pybind11.RCLError, InvalidNodeNameException):
        return None
    try:
        node = Node(node_name, context=ctx)
        got = {k: p.value for k, p in node._parameter_overrides.items()}
        node.destroy_node()
        return got
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.ros
@pytest.mark.slow
@settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow,
                                                                                  HealthCheck.function_scoped_fixture])
@given(text=parameter_texts())
# The cases of issue 19, each once: a '/*' section (ignored in process, applied on the graph:
# 18.0 against 64.4 mm), a glob section (rcl stops the node), a misspelt name (dropped), a
# name the launcher sets (the graph stalled), and an empty ros__parameters (rcl refuses it).
@example(text="joint_1_controller:\n  ros__parameters:\n    kp: 100.0\n/*:\n  ros__parameters:\n    kp: 400.0\n")
@example(text="joint_*_controller:\n  ros__parameters:\n    kp: 400.0\n")
@example(text="joint_1_controller:\n  ros__parameters:\n    kpp: 900.0\n")
@example(text="joint_1_controller:\n  ros__parameters:\n    joint: joint_2\n")
@example(text="/**:\n  ros__parameters:\n")
# Found by this test on 2026-12-21: rclpy's own use_sim_time as a double stopped the node as it started.
@example(text="/**:\n  ros__parameters:\n    use_sim_time: 0.0\n")
def test_an_accepted_parameter_file_means_what_rcl_makes_of_it(tmp_path, text):
    """The graph's meaning of a file is rcl's: a file the project accepts must give the
    in-process controller every value rcl hands its node, and rcl must read it at all. (The
    project may refuse more: unknown names, repeated keys, launcher-set names.)"""
    from arm_runtime.engine import controller_config

    path = tmp_path / "params.yaml"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape") if "\xff" not in text
                     else b"\xff\xfe" + text[2:].encode())
    try:
        check_run(["step"], ["pid"], control_period=0.01, duration=0.03, params_file=path)
    except ValueError:
        return
    node = f"{ARM_JOINTS[0]}_controller"
    rcl = rcl_overrides(path, node)
    assert rcl is not None, "accepted a file rcl refuses: the graph's nodes would not start"
    config = controller_config("pid", node, path)
    for name, value in rcl.items():
        if name in ROS_NODE_PARAMETERS:
            continue
        assert hasattr(config, name), f"rcl hands {node} {name!r}, which the controller never reads"
        assert getattr(config, name) == value, (name, getattr(config, name), value)
