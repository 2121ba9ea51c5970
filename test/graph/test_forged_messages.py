"""Forged messages on the wire (issue 19): a controller node that has the state of a
sample and the run description, then gets references with no points (per sample on /reference
it used to die of an IndexError, all three at once on a graph; the nodes now follow the latched
/reference/trajectory), counts and skips them, and answers the sample once the real reference
comes."""
from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from std_msgs.msg import Float64MultiArray, String

from arm_interfaces import topics
from arm_interfaces.messages import run_description
from arm_interfaces.ros_qos import qos_profile
from ros_harness import (fresh_domain, node_processes, pid_controller, probe_node, reference_at_rest, sample_at_rest,
                         spin_until)

pytestmark = pytest.mark.ros

NAMES = ("joint_1", "joint_2", "joint_3")


def test_forged_references_are_skipped_and_the_real_sample_is_answered():
    domain = fresh_domain()
    state, _ = sample_at_rest(0)
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = pid_controller(domain)
        procs.append(ctrl)
        qos, latched = qos_profile(topics.DATA_QOS), qos_profile(topics.LATCHED_QOS)
        pubs = {topics.JOINT_STATES: node.create_publisher(JointState, topics.JOINT_STATES, qos),
                topics.REFERENCE_TRAJECTORY: node.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                                                   latched),
                topics.ARM_RUN: node.create_publisher(String, topics.ARM_RUN, latched)}
        commands = []
        node.create_subscription(JointState, topics.JOINT_COMMANDS, commands.append, qos)
        spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()), 60, "the controller")
        pubs[topics.ARM_RUN].publish(run_description(100, 10_000_000, NAMES, "step"))
        pubs[topics.JOINT_STATES].publish(state)
        for _ in range(3):
            forged = JointTrajectory()
            forged.joint_names = list(NAMES)
            pubs[topics.REFERENCE_TRAJECTORY].publish(forged)
        ex.spin_once(timeout_sec=1.0)
        assert ctrl.alive() and not commands
        pubs[topics.REFERENCE_TRAJECTORY].publish(reference_at_rest())
        spin_until(ex, lambda: commands or not ctrl.alive(), 60, "a command")
        assert ctrl.alive(), ctrl.output
        assert list(commands[0].name) == ["joint_1"] and np.isfinite(commands[0].effort[0])
        ctrl.stop()
        assert "/reference/trajectory message ignored: reference trajectory with no points" in ctrl.output
        assert "Traceback" not in ctrl.output


def _forged() -> dict:
    """One message of each kind a node of the graph takes from the wire, each refused by its
    checks: the issue's reference with no points (now the latched one's), a state with fewer values than names, a
    status with two entries (only the recorder takes it), sample values with a power of 0.5
    (the supervisor and the recorder), joint_1's controller values with the simulator's three
    numbers and a layout of another law for it (the supervisor and the recorder: the first
    layout, the controller's own, stands), and a command for a joint the arm does not have."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from arm_interfaces.diagnostics import PidDiagnostics
    from arm_interfaces.messages import StatusLayout

    reference = JointTrajectory()
    reference.joint_names = list(NAMES)
    state = JointState()
    state.name, state.position, state.velocity, state.effort = list(NAMES), [0.0], [0.0], [0.0]
    status = DiagnosticArray()
    status.status = [DiagnosticStatus(message="running"), DiagnosticStatus(message="running")]
    command = JointState()
    command.name, command.effort = ["joint_9"], [1.0]
    values = Float64MultiArray(data=[5.0, 0.5, 0.0])
    node = topics.controller_node_name("joint_1")
    return {topics.REFERENCE_TRAJECTORY: reference, topics.JOINT_STATES: state, topics.ARM_STATUS: status,
            topics.ARM_VALUES: values, topics.JOINT_COMMANDS: command,
            topics.controller_values_topic(node): Float64MultiArray(data=[5.0, 1.0, 0.0]),
            topics.controller_layout_topic(node): StatusLayout.of(node, "pid", ["joint_1"], PidDiagnostics).message()}


# The forger's readers that let the run start (_flooded_launch): nobody takes from them, so they
# keep one message and ask for no resends.
HELD_OPEN = topics.Qos(reliability="best_effort", depth=1)

# A CDR header and a frame id that claims 4 GB: refused by the nodes' reader (arm_interfaces.cdr) by its size.
NO_JOINT_STATE = b"\x00\x01\x00\x00" + bytes(8) + b"\xff" * 8

RUN = ["--scenario", "step", "--controller", "mrac2", "--supervisor", "rules", "--duration", "10"]
# The graph's subscribers of each forged topic: the three controllers, the supervisor and the
# recorder for the reference; the controllers and the recorder for the state (no bundled decision
# unit reads it: the supervisor takes none); the supervisor and the recorder for the sample values
# and a controller's values and layout; the recorder alone for the status text; the simulator and
# the recorder for the commands.
JOINT_1_VALUES = topics.controller_values_topic(topics.controller_node_name("joint_1"))
JOINT_1_LAYOUT = topics.controller_layout_topic(topics.controller_node_name("joint_1"))
SUBSCRIBERS = {topics.REFERENCE_TRAJECTORY: 5, topics.JOINT_STATES: 4, topics.ARM_STATUS: 1, topics.ARM_VALUES: 2,
               topics.JOINT_COMMANDS: 2, JOINT_1_VALUES: 2, JOINT_1_LAYOUT: 2}


def _flooded_launch(tmp_path, composed: bool):
    """arm_launch of RUN while this process publishes forged messages, every 10 ms until the
    launch has ended (the recorder's drain too): first the reference alone, until every node
    has logged it (so that the issue's case is among each one's first refusals), then every kind.
    The run's sample 0 waits for one more subscriber of the state and the reference
    (``--extra-subscribers 1``), which this process becomes only once every kind is matched by
    every node that takes it: the composed graph runs its 1,000 samples in a fraction of a
    second, over before a forger that started with it would be matched on a loaded machine.
    (exit code, output, whether every kind reached every node before the launch ended)."""
    import subprocess
    import sys
    import time

    from diagnostic_msgs.msg import DiagnosticArray as Diagnostics

    domain = fresh_domain()
    forged = _forged()
    types = {topics.REFERENCE_TRAJECTORY: JointTrajectory, topics.JOINT_STATES: JointState, topics.ARM_STATUS: Diagnostics,
             topics.ARM_VALUES: Float64MultiArray, topics.JOINT_COMMANDS: JointState,
             JOINT_1_VALUES: Float64MultiArray, JOINT_1_LAYOUT: String}
    with probe_node(domain, "forger") as (node, _), open(tmp_path / "launch.log", "w") as out:
        # The latched ones latched, as the graph's are (a volatile one would not match their readers).
        latched = (JOINT_1_LAYOUT, topics.REFERENCE_TRAJECTORY)
        pubs = {t: node.create_publisher(types[t], t, qos_profile(topics.LATCHED_QOS if t in latched else topics.DATA_QOS))
                for t in forged}
        run = subprocess.Popen([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(domain),
                                *RUN, "--bag", str(tmp_path / "bag"), "--metrics-out", str(tmp_path / "graph.json"),
                                "--extra-subscribers", "1", *(["--composed"] if composed else [])],
                               stdout=out, stderr=subprocess.STDOUT, text=True)
        # A publisher's match count says nothing of when each subscriber has matched it (on a loaded
        # machine, seconds later): the reference goes alone until every node has logged it.
        references_first, everything, holding = True, False, True
        while run.poll() is None:
            if references_first:
                references_first = not _every_node_logged_the_reference((tmp_path / "launch.log").read_text())
            for topic, msg in forged.items():
                if topic == topics.REFERENCE_TRAJECTORY or not references_first:
                    pubs[topic].publish(msg)
            if not references_first:
                # Bytes that are no JointState at all, on the two topics the nodes read serialized.
                for topic in (topics.JOINT_STATES, topics.JOINT_COMMANDS):
                    pubs[topic].publish(NO_JOINT_STATE)
            everything = everything or (not references_first and all(
                pubs[t].get_subscription_count() >= n for t, n in SUBSCRIBERS.items()))
            if holding and everything:
                # Now sample 0 may go. Never spun: the run only needs them matched (HELD_OPEN).
                for kind, topic in ((JointState, topics.JOINT_STATES), (JointTrajectory, topics.REFERENCE_TRAJECTORY)):
                    node.create_subscription(kind, topic, lambda _: None, qos_profile(HELD_OPEN))
                holding = False
            time.sleep(0.01)
    return run.returncode, (tmp_path / "launch.log").read_text(), everything


# Refused as no reference before the run's came, as differing from it after.
REFERENCE_CASE = "/reference/trajectory message ignored: "
NODES = (*(f"{j}_controller" for j in NAMES), "supervisor")


def _every_node_logged_the_reference(output: str) -> bool:
    lines = output.splitlines()
    return all(any(f"[{name}]" in line and REFERENCE_CASE in line for line in lines) for name in NODES)


@pytest.mark.slow
@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_a_graph_flooded_with_forged_messages_runs_as_if_there_were_none(tmp_path, composed):
    """The whole lockstep graph, its nodes in separate processes or in one (--composed, where a
    controller's IndexError used to kill the launcher and leave the bag unclosed), while forged
    messages arrive on every topic its nodes take (on the state and the commands also bytes that
    are no JointState): every node counts and skips them, the run
    ends as the in-process run of the same scenario does, and the bag is closed (the recorder
    stops draining a publisher that never stops)."""
    import json
    import subprocess
    import sys

    from arm_graph.bag import bag_info, read_bag

    # The run starts only once the forger is matched (_flooded_launch), so the first launch should do; a
    # launch the forger still did not reach in time (its simulator refused no command) is tried again.
    for attempt in range(3):
        folder = tmp_path / f"attempt_{attempt}"
        folder.mkdir()
        code, output, reached = _flooded_launch(folder, composed)
        assert code == 0, output
        assert "Traceback" not in output
        # The forger's match counts can come true while the recorder drains, after the run: then the
        # simulator, which judges commands only while it runs, has refused none (seen once, loaded).
        reached = reached and json.loads((folder / "graph.json").read_text())["rejected_commands"] > 0
        if reached:
            break
    assert reached, "the forged messages never reached every node during the run (3 launches)"
    for name in NODES:
        mine = [line for line in output.splitlines() if f"[{name}]" in line]
        assert any(REFERENCE_CASE in line for line in mine), name
        assert len([line for line in mine if "message(s) ignored in all" in line]) == 1, (name, output)
    graph = json.loads((folder / "graph.json").read_text())
    assert graph["status"] == "finished" and graph["steps"] == 1000
    assert graph["rejected_commands"] > 0, "the simulator took forged commands and refused them"
    r = subprocess.run([sys.executable, "-m", "arm_graph.experiment", *RUN, "--quiet", "--out", str(tmp_path / "exp")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    in_process = json.loads((tmp_path / "exp" / "step" / "mrac2+rules" / "metrics.json").read_text())
    for key in ("rms_ee_error", "max_ee_error", "rms_joint_error"):
        assert graph[key] == in_process[key], key
    bag = folder / "bag"
    info = bag_info(bag)   # closed: metadata.yaml and the MCAP summary are written
    # The bag holds what was sent, the bytes that are no JointState too; they are left out, counted, when it is read.
    messages = read_bag(bag)
    for topic in (topics.JOINT_STATES, topics.JOINT_COMMANDS):
        assert messages.undecodable.get(topic, 0) > 0, topic
        assert info.topics[topic].message_count == len(messages[topic]) + messages.undecodable[topic]
    assert "do not decode as their topic's type" in messages.undecodable_line()
