"""The lockstep ROS graph against the in-process engine, and the bag's contents.

A lockstep run of the real node graph (separate processes over DDS, recorded
by the bag recorder) must give the same joint trajectory, to floating-point
identity, as ``arm_experiment`` of the same scenario and controller; two
lockstep runs must give the same bag contents; the bag holds every state,
reference and command of the run.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from arm_interfaces import topics
from arm_graph.bag import bag_info, read_bag, read_metadata
from arm_graph.bag_analysis import run_log_from_bag
from arm_graph.run_io import read_run_csv
from ros_harness import fresh_domain

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "0.6"


def _launch(tmp_path, name, scenario, controller, *extra):
    bag = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", scenario, "--controller",
                        controller, "--duration", DURATION, "--bag", str(bag), "--quiet",
                        "--isolated", "--domain-id", str(fresh_domain()), *extra], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return bag


def _experiment(tmp_path, scenario, controller):
    out = tmp_path / "experiment"
    r = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", scenario, "--controller",
                        controller, "--duration", DURATION, "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return read_run_csv(out / scenario / controller / "run.csv")


@pytest.mark.parametrize("scenario, controller", [("composite", "pid"), ("unknown_load", "computed_torque")])
def test_lockstep_bag_equals_in_process_run_bit_for_bit(tmp_path, scenario, controller):
    bag = _launch(tmp_path, "run", scenario, controller)
    log = run_log_from_bag(bag)
    csv = _experiment(tmp_path, scenario, controller)
    for i, j in enumerate(log.joint_names):
        assert np.array_equal(log.position[:, i], csv[f"q_{j}"]), j
        assert np.array_equal(log.velocity[:, i], csv[f"v_{j}"]), j
        assert np.array_equal(log.effort[:, i], csv[f"effort_{j}"]), j
        assert np.array_equal(log.command[:, i], csv[f"command_{j}"], equal_nan=True), j
        assert np.array_equal(log.ref_position[:, i], csv[f"ref_q_{j}"]), j
    assert np.array_equal(log.power, csv["power"]) and np.array_equal(log.load, csv["load"])
    assert log.status == "finished"


def test_two_lockstep_runs_record_identical_trajectories(tmp_path):
    a = read_bag(_launch(tmp_path, "a", "composite", "pid", "--composed"))
    b = read_bag(_launch(tmp_path, "b", "composite", "pid"))
    for topic in (topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.REFERENCE):
        key = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.name) if hasattr(m, "name") else ())
        ma = sorted((m for _, m in a[topic]), key=key)
        mb = sorted((m for _, m in b[topic]), key=key)
        assert len(ma) == len(mb) > 0
        for x, y in zip(ma, mb):
            if topic == topics.REFERENCE:
                assert [p.positions for p in x.points] == [p.positions for p in y.points]
            else:
                assert (list(x.position), list(x.velocity), list(x.effort)) == \
                       (list(y.position), list(y.velocity), list(y.effort))


def test_the_bag_holds_every_message_of_the_run(tmp_path):
    bag = _launch(tmp_path, "count", "power_failure", "pid")
    steps = round(float(DURATION) / 0.01)
    msgs = read_bag(bag)
    assert len(msgs[topics.JOINT_STATES]) == steps + 1
    assert len(msgs[topics.REFERENCE]) == steps + 1
    assert len(msgs[topics.CLOCK]) == steps + 1
    assert len(msgs[topics.ARM_STATUS]) == steps + 1
    assert len(msgs[topics.JOINT_COMMANDS]) == 3 * steps          # one per joint per step
    for node in ("joint_1_controller", "joint_2_controller", "joint_3_controller"):
        assert len(msgs[topics.controller_status_topic(node)]) == steps
    assert len(msgs[topics.ROBOT_DESCRIPTION]) == 1
    assert topics.PARAMETER_EVENTS in msgs and topics.ROSOUT in msgs
    meta = read_metadata(bag)
    assert meta["message_count"] == sum(len(v) for v in msgs.values())
    info = bag_info(bag)
    assert info.message_count == meta["message_count"]
