"""The arm_sim node over DDS, driven by a hand-written controller in the test process:
bad commands are refused and counted, a silent joint ends the run naming it, a
diverging plant ends with an error status, and the lockstep protocol waits."""
from __future__ import annotations

import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_interfaces.messages import joint_state, sample_of, status_values
from arm_interfaces.ros_qos import qos_profile
from ros_harness import NodeProcess, fresh_domain, node_processes, probe_node, ros_env, spin_until

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

PERIOD_NS = 10_000_000
NAMES = ("joint_1", "joint_2", "joint_3")


def _sim(domain, *extra):
    return NodeProcess("stanford_arm_sim.sim_node",
                       ["-p", "scenario:=parabolic", "-p", "required_subscribers:=1",
                        "-p", "required_command_publishers:=1", *extra], ros_env(domain))


class Driver:
    """Subscribes like a controller; records states and statuses; publishes commands."""

    def __init__(self, node):
        qos = qos_profile(topics.DATA_QOS)
        self.states, self.statuses, self.urdf = [], [], []
        node.create_subscription(JointState, topics.JOINT_STATES, self.states.append, qos)
        node.create_subscription(DiagnosticArray, topics.ARM_STATUS, self.statuses.append, qos)
        # The simulator waits for subscribers of /joint_states and of the latched reference.
        node.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, lambda m: None,
                                 qos_profile(topics.LATCHED_QOS), raw=True)
        node.create_subscription(String, topics.ROBOT_DESCRIPTION, self.urdf.append,
                                 qos_profile(topics.LATCHED_QOS))
        self.pub = node.create_publisher(JointState, topics.JOINT_COMMANDS, qos)

    def command(self, k, names, efforts):
        self.pub.publish(joint_state(names, k * PERIOD_NS, [], [], efforts))

    def wait_matched(self, ex, timeout=30):
        """The simulator starts once it sees our publisher, but our publisher may not have
        matched its subscription yet: a command published before that would be lost."""
        spin_until(ex, lambda: self.pub.get_subscription_count() >= 1, timeout, "the simulator's command subscription")

    def rejected(self):
        return max((int(status_values(s).get("rejected_commands", 0)) for s in self.statuses), default=0)

    def last_k(self):
        return sample_of(self.states[-1].header.stamp, PERIOD_NS) if self.states else -1


def test_bad_commands_are_refused_counted_and_the_plant_stays_finite():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        drv = Driver(node)
        sim = _sim(domain, "-p", "duration:=0.05")
        procs.append(sim)
        spin_until(ex, lambda: drv.states, 30, "sample 0")
        spin_until(ex, lambda: drv.urdf, 20, "the latched URDF")
        assert "<robot name=\"stanford_arm\">" in drv.urdf[0].data
        drv.wait_matched(ex)
        drv.command(0, ["joint_7"], [1.0])
        drv.command(0, ["joint_1", "joint_2", "joint_3"], [math.nan, 0.0, 0.0])
        drv.command(0, ["joint_1", "joint_2", "joint_3"], [0.0, math.inf, 0.0])
        # Every joint now has an entry from a message that was refused in part: the sample
        # must not advance. The simulator re-sends sample 0 while it waits (resend_interval),
        # its status counting the refusals; once all three are counted, give a sample 1
        # a generous grace period to show up.
        spin_until(ex, lambda: drv.rejected() == 3, 20, "three rejections in /arm_status")
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert drv.last_k() == 0, "a sample with refused commands must not advance"
        assert all(sample_of(m.header.stamp, PERIOD_NS) == 0 for m in drv.states)
        for k in range(5):
            drv.command(k, list(NAMES), [0.0, 0.0, 50.0])
            spin_until(ex, lambda: drv.last_k() == k + 1, 10, f"sample {k + 1}")
        assert sim.wait(20) == 0, sim.output
        spin_until(ex, lambda: status_values(drv.statuses[-1]).get("sample") == "5", 5, "final status")
        final = status_values(drv.statuses[-1])
        assert final["rejected_commands"] == "3"
        assert all(math.isfinite(x) for m in drv.states for x in (*m.position, *m.velocity, *m.effort))
        assert "unknown joint 'joint_7'" in sim.output and "non-finite effort" in sim.output
        assert "Traceback" not in sim.output


@pytest.mark.parametrize("rogue_effort, needle", [
    (7.0, "joint_1 got two different commands for sample 0 (0.0, then 7.0)"),
    # The very effort the controller sends: no harm done to the plant, but a second node
    # answers every sample, and the simulator still sees it (more answers than publications).
    (0.0, "joint_1 got 2 commands for sample 0, published 1 time(s)"),
])
def test_a_second_publisher_commanding_a_joint_is_counted_and_named_once(rogue_effort, needle):
    import rclpy

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        drv = Driver(node)
        rogue_node = rclpy.create_node("rogue", context=node.context)
        ex.add_node(rogue_node)
        rogue = rogue_node.create_publisher(JointState, topics.JOINT_COMMANDS, qos_profile(topics.DATA_QOS))
        # No re-sends: a re-sent sample may rightly be answered twice.
        sim = _sim(domain, "-p", "duration:=0.05", "-p", "resend_interval:=600.0", "-p", "command_timeout:=60.0")
        procs.append(sim)
        spin_until(ex, lambda: drv.states, 30, "sample 0")
        drv.wait_matched(ex)
        spin_until(ex, lambda: rogue.get_subscription_count() >= 1, 30, "the rogue matched")
        for k in range(5):
            # The controller and the rogue both answer joint_1 of sample k.
            drv.command(k, ["joint_1", "joint_2"], [0.0, 0.0])
            rogue.publish(joint_state(["joint_1"], k * PERIOD_NS, [], [], [rogue_effort]))
            ex.spin_once(timeout_sec=0.05)
            drv.command(k, ["joint_3"], [50.0])
            spin_until(ex, lambda: drv.last_k() == k + 1, 10, f"sample {k + 1}")
        assert sim.wait(20) == 0, sim.output
        spin_until(ex, lambda: status_values(drv.statuses[-1]).get("sample") == "5", 5, "final status")
        ex.remove_node(rogue_node)
        rogue_node.destroy_node()
    conflicts = int(status_values(drv.statuses[-1])["command_conflicts"])
    assert conflicts == 5, sim.output
    assert sim.output.count("a second publisher commands it") == 1, sim.output
    assert "/rogue (gid " in sim.output and needle in sim.output, sim.output


def test_a_silent_joint_ends_the_run_with_an_error_naming_it():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        drv = Driver(node)
        sim = _sim(domain, "-p", "command_timeout:=1.0")
        procs.append(sim)
        spin_until(ex, lambda: drv.states, 30, "sample 0")
        drv.wait_matched(ex)
        drv.command(0, ["joint_1", "joint_2"], [0.0, 0.0])   # joint_3 never answers
        assert sim.wait(20) == 1, sim.output
        spin_until(ex, lambda: any(s.status[0].level == s.status[0].ERROR for s in drv.statuses), 5, "error status")
        err = [s for s in drv.statuses if s.status[0].level == s.status[0].ERROR][-1]
        assert "joint_3" in status_values(err)["error"] and "joint_1" not in status_values(err)["error"]
        assert "no command from joint_3 for sample 0" in sim.output


def test_a_diverging_plant_ends_the_run_with_an_error_status():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        drv = Driver(node)
        sim = _sim(domain, "-p", "effort_limits:=[1.0e308, 1.0e308, 1.0e308]")
        procs.append(sim)
        spin_until(ex, lambda: drv.states, 30, "sample 0")
        drv.wait_matched(ex)
        k = 0
        while sim.alive() and k < 20:
            drv.command(k, list(NAMES), [1e308, -1e308, 1e308])
            ex.spin_once(timeout_sec=0.2)
            k = max(k, drv.last_k())
        assert sim.wait(20) == 1, sim.output
        spin_until(ex, lambda: any(s.status[0].message == "diverged" for s in drv.statuses), 5, "diverged status")
        assert "non-finite plant state" in sim.output
        assert all(math.isfinite(x) for m in drv.states for x in m.position)


def test_unknown_scenario_exits_2_with_one_line():
    domain = fresh_domain()
    with node_processes() as procs:
        sim = NodeProcess("stanford_arm_sim.sim_node", ["-p", "scenario:=no_such_motion"], ros_env(domain))
        procs.append(sim)
        assert sim.wait(30) == 2
        assert "unknown scenario 'no_such_motion'" in sim.output
        assert "Traceback" not in sim.output


def test_unknown_actuator_exits_2_with_one_line():
    domain = fresh_domain()
    with node_processes() as procs:
        sim = NodeProcess("stanford_arm_sim.sim_node", ["-p", "actuator:=hydraulic"], ros_env(domain))
        procs.append(sim)
        assert sim.wait(30) == 2
        assert "actuator must be one of torque, dc_motor" in sim.output
        assert "Traceback" not in sim.output


def _recorded_errors(bag):
    from arm_graph.bag import read_bag

    msgs = read_bag(bag)
    def level(s):  # a `byte` field: bytes from rclpy, int or bytes from the MCAP decoder
        return s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)

    return [s for _, m in msgs[topics.ARM_STATUS] for s in m.status if level(s) == 2], msgs


def test_silent_joint_and_divergence_are_recorded_in_a_closed_bag(tmp_path):
    """The error that ends a run is in the bag, and the bag is complete (metadata written)."""
    from arm_graph.bag import read_metadata

    for name, extra, efforts, needle in (
            ("silent", ["-p", "command_timeout:=1.0"], None, "no command from joint_3"),
            ("diverged", ["-p", "effort_limits:=[1.0e308, 1.0e308, 1.0e308]"], [1e308, -1e308, 1e308],
             "non-finite plant state")):
        domain = fresh_domain()
        bag = tmp_path / name
        with node_processes() as procs, probe_node(domain) as (node, ex):
            drv = Driver(node)
            rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={bag}"], ros_env(domain))
            procs.append(rec)
            sim = NodeProcess("stanford_arm_sim.sim_node",
                              ["-p", "scenario:=parabolic", "-p", "required_subscribers:=2",
                               "-p", "required_command_publishers:=1", *extra], ros_env(domain))
            procs.append(sim)
            spin_until(ex, lambda: drv.states, 30, "sample 0")
            drv.wait_matched(ex)
            k = 0
            while sim.alive() and k < 20:
                if efforts is None:
                    drv.command(k, ["joint_1", "joint_2"], [0.0, 0.0])   # joint_3 stays silent
                else:
                    drv.command(k, list(NAMES), efforts)
                ex.spin_once(timeout_sec=0.2)
                k = max(k, drv.last_k())
            assert sim.wait(30) == 1, sim.output
            assert rec.stop() == 0, rec.output
        errors, msgs = _recorded_errors(bag)
        assert errors and needle in status_values_from(errors[-1])["error"], (name, errors)
        assert read_metadata(bag)["message_count"] == sum(len(v) for v in msgs.values())


def status_values_from(status):
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize("extra, needle", [
    (["-p", "metrics_file:=/no/such/folder/m.json"], "metrics_file /no/such/folder/m.json: folder /no/such/folder"),
    (["-p", "duration:=0.004"], "shorter than one control period"),
    (["-p", "control_period:=0.003"], "whole multiple"),
])
def test_bad_start_parameters_exit_2_with_one_line_before_the_run(extra, needle):
    with node_processes() as procs:
        sim = _sim(fresh_domain(), *extra)
        procs.append(sim)
        assert sim.wait(30) == 2, sim.output
    assert needle in sim.output and "Traceback" not in sim.output, sim.output
    assert "waiting for" not in sim.output, "refused before it waited for the graph"


def test_a_second_simulator_on_the_domain_is_warned_about():
    domain = fresh_domain()
    with node_processes() as procs:
        # Neither ever starts (no subscribers): both wait, and look at the graph meanwhile.
        sims = [_sim(domain, "-p", "start_timeout:=6.0") for _ in range(2)]
        procs.extend(sims)
        for sim in sims:
            assert sim.wait(40) == 1
    assert all("1 other arm_sim node(s) on ROS_DOMAIN_ID" in sim.output for sim in sims), \
        [sim.output for sim in sims]
    assert all(sim.output.count("other arm_sim") == 1 for sim in sims)


def test_a_malformed_scenario_file_exits_2_naming_file_and_key(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("name: big\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\npreamble: {duration: 0.2, amplitude: big}\n"
                    "segments: [{type: cosine, duration: 0.8, amplitude: 0.1, cycles: abc}]\n")
    with node_processes() as procs:
        sim = NodeProcess("stanford_arm_sim.sim_node", ["-p", f"scenario:={path}"], ros_env(fresh_domain()))
        procs.append(sim)
        assert sim.wait(30) == 2, sim.output
    assert f"{path}: segment 0 (cosine): cycles" in sim.output and "Traceback" not in sim.output, sim.output


def test_a_duration_that_ends_the_scenario_before_an_event_is_warned_about():
    """Started by hand, ``arm_sim`` accepts it (the front ends refuse it without
    --drop-late-events), but says which events will not happen."""
    sim = _sim(fresh_domain(), "-p", "scenario:=unknown_load", "-p", "duration:=0.3", "-p", "start_timeout:=0.5")
    assert sim.wait(30) == 1, sim.output           # nobody joins: "graph not ready"
    assert "duration 0.3 s ends unknown_load before grasp at 0.6 s: not applied" in sim.output, sim.output
    assert "WARN" in sim.output


def test_a_supervised_lockstep_run_goes_on_without_the_supervisor_until_its_last_sample():
    """Issue 25: the simulator used to wait for the supervisor's decisions of k before it
    published k+1 (a full extra hop every sample). Now it publishes k+1 as soon as every
    command of k is in (the supervised controllers wait for the supervisor instead); only the
    last controlled sample waits for /supervisor/settled, so that every decision is made and
    recorded before the run ends; missing, the timeout names it."""
    from arm_interfaces.messages import settled_msg

    for signal in (True, False):
        domain = fresh_domain()
        with node_processes() as procs, probe_node(domain) as (node, ex):
            drv = Driver(node)
            settled = node.create_publisher(JointState, topics.SUPERVISOR_SETTLED, qos_profile(topics.DATA_QOS))
            sim = _sim(domain, "-p", "wait_for_supervisor:=true", "-p", "duration:=0.05", "-p", "command_timeout:=2.0")
            procs.append(sim)
            spin_until(ex, lambda: drv.states, 30, "sample 0")
            drv.wait_matched(ex)
            spin_until(ex, lambda: settled.get_subscription_count() >= 1, 30, "the simulator's signal subscription")
            for k in range(5):     # 0.05 s: samples 0..4 are controlled, 5 is the final one
                drv.command(k, list(NAMES), [0.0, 0.0, 0.0])
                if k < 4:
                    spin_until(ex, lambda k=k: drv.last_k() == k + 1, 30, f"sample {k + 1} without the supervisor")
            grace_end = time.monotonic() + 0.5
            while time.monotonic() < grace_end:
                ex.spin_once(timeout_sec=0.05)
            assert drv.last_k() == 4, "the last controlled sample waits for the supervisor"
            if signal:
                settled.publish(settled_msg(4 * PERIOD_NS, NAMES, [float("nan")] * 3))
                assert sim.wait(20) == 0, sim.output
                spin_until(ex, lambda: drv.last_k() == 5, 5, "the final sample")
            else:
                assert sim.wait(20) == 1, sim.output
                assert "no /supervisor/settled from the supervisor for sample 4, the last one, within 2.0 s" \
                    in sim.output, sim.output


def test_the_status_text_goes_out_on_change_on_its_heartbeat_and_at_the_end():
    """/arm_status on change (a refused command at sample 4), every second of simulated time
    (10 samples at T = 0.1 s), and for the final sample; every sample's numbers on
    /arm_status/values; the run description latched before sample 0."""
    import json

    from std_msgs.msg import Float64MultiArray

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        drv = Driver(node)
        values, run = [], []
        node.create_subscription(Float64MultiArray, topics.ARM_VALUES, values.append, qos_profile(topics.DATA_QOS))
        node.create_subscription(String, topics.ARM_RUN, run.append, qos_profile(topics.LATCHED_QOS))
        # No re-sends: each sample is published once, so its status is sent at most once.
        sim = _sim(domain, "-p", "control_period:=0.1", "-p", "duration:=2.5", "-p", "resend_interval:=600.0",
                   "-p", "command_timeout:=60.0")
        procs.append(sim)
        spin_until(ex, lambda: drv.states and run, 30, "sample 0 and the run description")
        drv.wait_matched(ex)
        period = 100_000_000
        # Held where it starts (gravity compensated, damped): no end stop hit, no saturation, so
        # the counters change only with the refused command.
        import numpy as np

        from stanford_arm_sim.arm import StanfordArm

        arm, q0 = StanfordArm(), np.array(drv.states[0].position)
        for k in range(25):
            if k == 3:
                drv.pub.publish(joint_state(["joint_9"], k * period, [], [], [0.0]))   # refused: counted
            q, v = np.array(drv.states[-1].position), np.array(drv.states[-1].velocity)
            u = arm.gravity(q) + 20.0 * (q0 - q) - 5.0 * v
            drv.pub.publish(joint_state(list(NAMES), k * period, [], [], u))
            spin_until(ex, lambda: drv.states and sample_of(drv.states[-1].header.stamp, period) == k + 1, 10,
                       f"sample {k + 1}")
        assert sim.wait(20) == 0, sim.output
        spin_until(ex, lambda: len(values) == 26 and drv.statuses
                   and drv.statuses[-1].status[0].message == "finished", 10, "the final sample")
    description = json.loads(run[0].data)
    assert description["final_sample"] == 25 and description["status_heartbeat_samples"] == 10
    assert [m.data[0] for m in values] == list(range(26)) and all(list(m.data[1:]) == [1.0, 0.0] for m in values)
    sent = [(int(status_values(m)["sample"]), status_values(m)) for m in drv.statuses]
    samples = [k for k, _ in sent]
    assert samples[0] == 0 and samples[-1] == 25 and {10, 20} <= set(samples) and 4 in samples, samples
    assert len(samples) < 26 // 2, "the status text went out per sample"
    assert sent[samples.index(4)][1]["rejected_commands"] == "1"
    assert all(v["rejected_commands"] == ("1" if k >= 4 else "0") for k, v in sent)
    assert "power" not in sent[0][1] and sent[-1][1]["mode"] == "lockstep"
    # Between two messages nothing changed: each one off the heartbeat differs from the one before.
    strip = lambda v: {key: x for key, x in v.items() if key != "sample"}   # noqa: E731
    for (k, v), (_, before) in zip(sent[1:], sent):
        assert k % 10 == 0 or k == 25 or strip(v) != strip(before), (k, v, before)
