"""Forged messages on the wire (issue 19): a controller node that has the state and the
status of a sample, then gets /reference messages with no points for it, counts and skips
them (it used to die of an IndexError, all three at once on a graph), and answers the
sample once the real reference comes."""
from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from diagnostic_msgs.msg import DiagnosticArray

from arm_interfaces import topics
from arm_interfaces.messages import encode_sample
from arm_interfaces.ros_qos import qos_profile
from arm_interfaces.signals import Observation, ReferencePoint
from ros_harness import NodeProcess, fresh_domain, node_processes, probe_node, ros_env, spin_until

pytestmark = pytest.mark.ros

NAMES = ("joint_1", "joint_2", "joint_3")


def test_forged_references_are_skipped_and_the_real_sample_is_answered():
    domain = fresh_domain()
    ref = ReferencePoint(np.array([0.1, 0.8, 0.6]), np.zeros(3), np.zeros(3))
    obs = Observation(k=0, t=0.0, position=np.array([0.0, 0.8, 0.6]), velocity=np.zeros(3), effort=np.zeros(3),
                      reference=ref, reference_next=ref, power=True, load=False)
    state, reference, status, _ = encode_sample(NAMES, obs, 10_000_000, {})
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = NodeProcess("nn_controllers.controller_node",
                           ["-r", "__node:=joint_1_controller", "-p", "joint:=joint_1", "-p", "controller:=pid"],
                           ros_env(domain))
        procs.append(ctrl)
        qos = qos_profile(topics.DATA_QOS)
        pubs = {t: node.create_publisher(m, t, qos) for t, m in ((topics.JOINT_STATES, JointState),
                                                                  (topics.REFERENCE, JointTrajectory),
                                                                  (topics.ARM_STATUS, DiagnosticArray))}
        commands = []
        node.create_subscription(JointState, topics.JOINT_COMMANDS, commands.append, qos)
        spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()), 60, "the controller")
        pubs[topics.ARM_STATUS].publish(status)
        pubs[topics.JOINT_STATES].publish(state)
        for _ in range(3):
            forged = JointTrajectory()
            forged.header.stamp = reference.header.stamp
            forged.joint_names = list(NAMES)
            pubs[topics.REFERENCE].publish(forged)
        ex.spin_once(timeout_sec=1.0)
        assert ctrl.alive() and not commands
        pubs[topics.REFERENCE].publish(reference)
        spin_until(ex, lambda: commands or not ctrl.alive(), 60, "a command")
        assert ctrl.alive(), ctrl.output
        assert list(commands[0].name) == ["joint_1"] and np.isfinite(commands[0].effort[0])
        ctrl.stop()
        assert "reference message ignored: reference with 3 joints and 0 points" in ctrl.output
        assert "Traceback" not in ctrl.output
