"""One parameter file, one meaning (issue 19): in process, on the graph and in rclpy itself.

The sections of a ``--params-file`` resolve by rcl's rules everywhere
(arm_interfaces/param_file.py); what they do not resolve, and names the nodes
would not use (a misspelt ``kpp``) or that the launcher sets (``joint``), are
refused before anything starts, by ``arm_experiment`` and ``arm_launch`` with
the same line.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ros_harness import fresh_domain

PID = "  ros__parameters:\n    kp: {kp}\n    kd: 40.0\n"


def experiment(tmp_path, params, *extra):
    files = ["--params-file", str(params)] if params else []
    return subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", "step", "--controller", "pid",
                           "--duration", "0.5", "--quiet", "--out", str(tmp_path / "exp"), *files, *extra],
                          capture_output=True, text=True, timeout=300)


def launch(params, *extra):
    return subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id",
                           str(fresh_domain()), "--scenario", "step", "--controller", "pid", "--duration", "0.5",
                           "--quiet", "--params-file", str(params), *extra],
                          capture_output=True, text=True, timeout=300)


def refusal(r) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [line for line in r.stderr.splitlines() if "error:" in line]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0].split("error:", 1)[1].strip()


BAD = {
    # rcl stops a node whose file has a glob section; in process it was ignored (18.0 vs 64.4 mm)
    "glob": ("joint_*_controller:\n" + PID.format(kp=900.0), ["'joint_*_controller'", "glob"]),
    "misspelt": ("joint_1_controller:\n  ros__parameters:\n    kpp: 900.0\n", ["'joint_1_controller'", "'kpp'"]),
    "launcher_set": ("joint_1_controller:\n  ros__parameters:\n    joint: joint_2\n",
                     ["'joint_1_controller'", "'joint'", "launcher"]),
    "wildcard_sets_period": ("/**:\n  ros__parameters:\n    control_period: 0.02\n", ["'/**'", "'control_period'"]),
    "dead_section": ("arm_sim:\n  ros__parameters:\n    kp: 1.0\n", ["'arm_sim'", "matches no controller node"]),
    "namespace": ("ns:\n  joint_1_controller:\n" + "  " + PID.format(kp=1.0).replace("\n    ", "\n      "),
                  ["'ns'", "full name"]),
    "too big": ("joint_1_controller:\n  ros__parameters:\n    kp: 1.0\n" + "# padding\n" * 500_000,
                ["bytes, more than the 4194304 bytes"]),
    "duplicate": ("joint_1_controller:\n  ros__parameters:\n    kp: 1.0\n    kp: 2.0\n", ["'kp'", ":4", ":3"]),
    # rcl: "Cannot have a value before ros__parameters"; in process it meant "no parameters"
    "empty_section": ("/**:\n  ros__parameters:\n", ["'/**'", "ros__parameters is empty"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.slow
def test_both_front_ends_refuse_up_front_with_the_same_line(tmp_path, case):
    text, needles = BAD[case]
    params = tmp_path / "params.yaml"
    params.write_text(text)
    a, b = refusal(experiment(tmp_path, params)), refusal(launch(params))
    assert a == b
    assert str(params) in a
    for needle in needles:
        assert needle in a, a
    assert not (tmp_path / "exp").exists()


@pytest.mark.slow
def test_an_alias_bomb_is_refused_before_any_node_starts(tmp_path):
    from test_yaml_io import BOMB
    params = tmp_path / "params.yaml"
    params.write_text(BOMB)
    a, b = refusal(experiment(tmp_path, params)), refusal(launch(params))
    assert a == b and "aliases" in a


@pytest.mark.ros
def test_wildcard_sections_give_the_same_metrics_in_process_and_on_the_graph(tmp_path):
    # '/*' (any root node) after the node's own section overrides it, '/**' never does:
    # joint_1 runs kp 900, joints 2 and 3 kp 400 (rcl's order, measured in test_sections_match_rclpy).
    params = tmp_path / "params.yaml"
    params.write_text("joint_1_controller:\n" + PID.format(kp=100.0) + "/*:\n  ros__parameters:\n    kp: 400.0\n"
                      "/**:\n  ros__parameters:\n    kp: 7.0\n"
                      "/**/joint_1_controller:\n  ros__parameters:\n    kp: 900.0\n")
    r = experiment(tmp_path, params)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "graph.json"
    g = launch(params, "--metrics-out", str(out))
    assert g.returncode == 0, g.stdout + g.stderr
    in_process = json.loads((tmp_path / "exp" / "step" / "pid" / "metrics.json").read_text())
    graph = json.loads(out.read_text())
    for key in ("rms_ee_error", "max_ee_error", "rms_joint_error"):
        assert graph[key] == in_process[key], key
    # and the file did change the run: the bundled gains give another error
    assert experiment(tmp_path / "bundled", None).returncode == 0
    bundled = json.loads((tmp_path / "bundled" / "exp" / "step" / "pid" / "metrics.json").read_text())
    assert bundled["rms_ee_error"] != in_process["rms_ee_error"]


SECTION_LAYOUTS = [
    "/*:\n  ros__parameters:\n    x: 1\n",
    "joint_1_controller:\n  ros__parameters:\n    x: 3\n/**:\n  ros__parameters:\n    x: 4\n",
    "joint_1_controller:\n  ros__parameters:\n    x: 3\n/*:\n  ros__parameters:\n    x: 5\n",
    "joint_1_controller:\n  ros__parameters:\n    x: 3\n'**':\n  ros__parameters:\n    x: 6\n",
    "/ns/joint_1_controller:\n  ros__parameters:\n    x: 7\n",
    "/joint_1_controller:\n  ros__parameters:\n    x: 8\njoint_1_controller:\n  ros__parameters:\n    x: 9\n",
    "/*/joint_1_controller:\n  ros__parameters:\n    x: 10\n",
    "/**/joint_1_controller:\n  ros__parameters:\n    x: 11\n/**:\n  ros__parameters:\n    x: 12\n    y: 1\n",
    "/**:\n  ros__parameters:\n    x: 13\n/*:\n  ros__parameters:\n    x: 14\n",
]


@pytest.mark.ros
@pytest.mark.parametrize("text", SECTION_LAYOUTS)
def test_sections_match_rclpy(tmp_path, text):
    """What rclpy hands a node started as the launcher starts it (-p values, then the file)."""
    import rclpy
    from rclpy.node import Node

    from arm_interfaces.param_file import node_parameters

    path = tmp_path / "p.yaml"
    path.write_text(text)
    ctx = rclpy.Context()
    rclpy.init(args=["probe", "--ros-args", "-p", "z:=0", "--params-file", str(path)], context=ctx,
               domain_id=fresh_domain())
    try:
        node = Node("joint_1_controller", context=ctx)
        got = {k: p.value for k, p in node._parameter_overrides.items() if k != "z"}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert node_parameters(path, "joint_1_controller") == got
