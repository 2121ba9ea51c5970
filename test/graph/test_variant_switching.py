"""MRAC variant switches through the standard parameter service, on the lockstep graph.

A test node acts like ``ros2 param set``: it sends parameter requests to the
running joint controllers (apply_at_sample and variant atomically, as a
supervisor does), one with a variant the controller must refuse (plain
SetParameters) and one for a sample already past. The run must record the
switches (controller status, /parameter_events), keep the refused controller
on its old variant, and give - to the last bit - the trajectory the in-process
engine gives with the same changes (arm_experiment --change).
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_graph.bag import read_bag
from arm_interfaces.ros_qos import qos_profile
from ros_harness import assert_bag_equals_csv, call_service, fresh_domain, probe_node, recorded_variants, spin_until

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "1.5"
CHANGES = [(40, "joint_1", 1), (70, "joint_2", 3), (110, "joint_1", 2)]


def _int(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value))


def _set(node, ex, target, params, atomically=True):
    """SetParametersAtomically (all or nothing), or SetParameters as `ros2 param set` sends it."""
    srv, name = (SetParametersAtomically, "set_parameters_atomically") if atomically else \
        (SetParameters, "set_parameters")
    client = node.create_client(srv, f"/{target}/{name}")
    response = call_service(ex, client, srv.Request(parameters=params))
    return response.result if atomically else response.results[0]


def test_switches_via_set_parameters_are_recorded_and_match_the_engine(tmp_path):
    domain = fresh_domain()
    bag = tmp_path / "switches"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "arm_graph.launcher", "--scenario", "composite", "--controller", "mrac2",
         "--duration", DURATION, "--drop-late-events", "--bag", str(bag), "--quiet", "--isolated", "--domain-id", str(domain),
         "--extra-subscribers", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        with probe_node(domain) as (node, ex):
            # The recorder must already hear every controller's /parameter_events, or the requests
            # below are not in the bag: a controller joins the run (subscribes to /joint_states)
            # only once its parameter-event publisher has matched the recorder.
            controllers = {f"{j}_controller" for j in ("joint_1", "joint_2", "joint_3")}
            spin_until(ex, lambda: controllers <= {i.node_name for i in
                                                   node.get_subscriptions_info_by_topic(topics.JOINT_STATES)},
                       60, "every controller to join the run")
            for k, joint, variant in CHANGES:
                result = _set(node, ex, f"{joint}_controller", [_int("apply_at_sample", k), _int("variant", variant)])
                assert result.successful, result.reason
            refused = _set(node, ex, "joint_3_controller", [_int("variant", 7)], atomically=False)
            assert not refused.successful and "variant" in refused.reason
            # Subscribing last releases sample 0: every request above was answered before the run began.
            qos = qos_profile(topics.DATA_QOS)
            seen = []
            node.create_subscription(JointState, topics.JOINT_STATES, seen.append, qos)
            node.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, lambda m: None,
                                     qos_profile(topics.LATCHED_QOS), raw=True)
            spin_until(ex, lambda: len(seen) >= 10, 120, "the run to start")
            past = _set(node, ex, "joint_2_controller", [_int("apply_at_sample", 1), _int("variant", 1)])
            assert not past.successful and "already been controlled" in past.reason
        out, _ = launcher.communicate(timeout=300)
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.communicate()
    assert launcher.returncode == 0, out

    msgs = read_bag(bag)
    variants = {}
    for j in ("joint_1", "joint_2", "joint_3"):
        variants[j] = recorded_variants(msgs, j)
    steps = len(variants["joint_1"])
    k = np.arange(steps)
    assert np.array_equal(variants["joint_1"], np.where((k >= 40) & (k < 110), 1, 2))
    assert np.array_equal(variants["joint_2"], np.where(k >= 70, 3, 2))
    assert np.all(variants["joint_3"] == 2), "a refused variant must leave the controller on its old one"
    changed = [(e.node, p.name, p.value.integer_value) for _, e in msgs[topics.PARAMETER_EVENTS]
               for p in e.changed_parameters if p.name == "variant"]
    assert ("/joint_1_controller", "variant", 1) in changed and ("/joint_2_controller", "variant", 3) in changed
    assert not any(node == "/joint_3_controller" for node, _, _ in changed)

    out_dir = tmp_path / "experiment"
    r = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", "composite",
                        "--controller", "mrac2", "--duration", DURATION, "--drop-late-events", "--out", str(out_dir), "--quiet",
                        *[a for k, j, v in CHANGES for a in ("--change", f"{k}:{j}:variant={v}")]],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert_bag_equals_csv(bag, out_dir / "composite" / "mrac2" / "run.csv")
