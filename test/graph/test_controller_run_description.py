"""A controller node without /arm_status (docs/decisions.md, 2026-12-20): it holds sample 0
until the simulator's latched run description (/arm_run) is in, answers every running
sample and every re-send of one, does not answer the final sample, and refuses a forged
description in one counted line."""
from __future__ import annotations

import json

import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_interfaces.messages import run_description, sample_of
from arm_interfaces.ros_qos import qos_profile
from ros_harness import (fresh_domain, node_processes, pid_controller, probe_node, reference_at_rest, sample_at_rest,
                         spin_until)

pytestmark = pytest.mark.ros

NAMES = ("joint_1", "joint_2", "joint_3")
PERIOD_NS = 10_000_000
FINAL = 2


def test_a_controller_answers_without_arm_status_and_leaves_the_final_sample_unanswered():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = pid_controller(domain)
        procs.append(ctrl)
        qos = qos_profile(topics.DATA_QOS)
        pub_state = node.create_publisher(JointState, topics.JOINT_STATES, qos)
        pub_ref = node.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY, qos_profile(topics.LATCHED_QOS))
        pub_ref.publish(reference_at_rest(PERIOD_NS))
        pub_run = node.create_publisher(String, topics.ARM_RUN, qos_profile(topics.LATCHED_QOS))
        commands = []
        node.create_subscription(JointState, topics.JOINT_COMMANDS, commands.append, qos)
        spin_until(ex, lambda: pub_state.get_subscription_count() and pub_ref.get_subscription_count()
                   and pub_run.get_subscription_count(), 60, "the controller")

        def publish(k):
            state, _ = sample_at_rest(k, PERIOD_NS)
            pub_state.publish(state)

        def answered():
            return [sample_of(m.header.stamp, PERIOD_NS) for m in commands]

        publish(0)
        ex.spin_once(timeout_sec=1.0)
        assert ctrl.alive() and not commands, "sample 0 answered before the run description"
        pub_run.publish(String(data="{"))   # forged: refused, sample 0 still held
        ex.spin_once(timeout_sec=1.0)
        assert not commands
        pub_run.publish(run_description(FINAL, PERIOD_NS, NAMES, "parabolic"))
        spin_until(ex, lambda: answered() == [0], 30, "the answer to sample 0")
        publish(1)
        spin_until(ex, lambda: answered() == [0, 1], 30, "the answer to sample 1")
        publish(1)                                # re-sent: answered again, the same effort
        spin_until(ex, lambda: answered() == [0, 1, 1], 30, "the answer to sample 1 re-sent")
        assert commands[1].effort[0] == commands[2].effort[0]
        forged = json.loads(run_description(FINAL + 5, PERIOD_NS, NAMES, "parabolic").data)
        pub_run.publish(String(data=json.dumps(forged)))   # a second, different description
        publish(FINAL)
        for _ in range(10):
            ex.spin_once(timeout_sec=0.1)
        assert answered() == [0, 1, 1], "the final sample was answered"
        # No subscription of the controller's on /arm_status: it is not among its readers.
        assert not node.get_subscriptions_info_by_topic(topics.ARM_STATUS)
        assert ctrl.stop() == 0
    assert "/arm_run message ignored: run description is not JSON" in ctrl.output
    assert f"/arm_run message ignored: final sample {FINAL + 5}, after a description with final sample {FINAL}" \
        in ctrl.output
    assert "2 message(s) ignored in all" in ctrl.output
    assert "Traceback" not in ctrl.output
