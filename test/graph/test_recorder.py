"""Integration tests of the bag_recorder node and arm_bag_repair: real processes over DDS."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import rclpy
from mcap.reader import make_reader
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from arm_graph import bag
from arm_graph.launcher import claim_domain
from arm_graph.recorder_node import offered_qos, request_matching
from arm_interfaces.ros_qos import qos_profile
from arm_interfaces.topics import DATA_QOS, JOINT_STATES, ROSOUT

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

BIN = Path(sys.executable).parent
MATCH_TIMEOUT_S = 20.0
EXIT_TIMEOUT_S = 15.0


@pytest.fixture()
def domain_id():
    """Each test on a DDS domain of its own (held exclusively by this process)."""
    return claim_domain()


@pytest.fixture()
def ros_env(domain_id):
    """The environment of this test's ROS processes: its own domain, localhost only."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain_id))
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield dict(os.environ)


@pytest.fixture()
def context(ros_env, domain_id):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


class Talker:
    """A JointState publisher in the test process, one per test: it matches that test's recorder."""

    def __init__(self, context, topic=JOINT_STATES):
        self.node = rclpy.create_node("bag_test_talker", context=context)
        self.pub = self.node.create_publisher(JointState, topic, qos_profile(DATA_QOS))
        self.sent: list[JointState] = []

    def wait_for_recorder(self) -> None:
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while self.pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder never subscribed"
            time.sleep(0.05)

    def publish(self, i: int) -> None:
        msg = JointState(name=["j1", "j2"], position=[i / 7, i * math.pi], velocity=[-i * 0.1])
        msg.header.stamp.sec = i
        self.pub.publish(msg)
        self.sent.append(msg)

    def wait_acked(self) -> None:
        assert self.pub.wait_for_all_acked(Duration(seconds=10)), "the recorder did not ack"

    def close(self) -> None:
        self.node.destroy_node()


@pytest.fixture
def talker(context):
    t = Talker(context)
    yield t
    t.close()


@contextmanager
def recorder(ros_env, log: Path, output: Path, *params: str):
    """A running bag_recorder process; killed at exit if the test has not stopped it."""
    args = [str(BIN / "bag_recorder"), "--ros-args", "-p", f"output:={output}"]
    for p in params:
        args += ["-p", p]
    with open(log, "w") as out:
        proc = subprocess.Popen(args, env=ros_env, stdout=out, stderr=subprocess.STDOUT)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def raw_messages(folder, topic):
    with open(bag.mcap_file(folder), "rb") as f:
        return [m.data for _, c, m in make_reader(f).iter_messages(topics=[topic])]


def same(a: JointState, b) -> bool:
    return (list(a.name) == list(b.name)
            and [x.hex() for x in a.position] == [x.hex() for x in b.position]
            and [x.hex() for x in a.velocity] == [x.hex() for x in b.velocity]
            and a.header.stamp.sec == b.header.stamp.sec)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: signal.Signals(s).name)
def test_stop_signal_leaves_a_complete_bag_with_every_message(tmp_path, ros_env, talker, stop):
    n = 300
    output, log = tmp_path / "run", tmp_path / "recorder.log"
    with recorder(ros_env, log, output) as proc:
        talker.wait_for_recorder()
        for i in range(n):
            talker.publish(i)
        talker.wait_acked()
        proc.send_signal(stop)
        assert proc.wait(EXIT_TIMEOUT_S) == 0, log.read_text()
    text = log.read_text()
    assert "Traceback" not in text, text

    info = bag.bag_info(output)
    assert info.topics[JOINT_STATES].message_count == n
    assert info.topics[JOINT_STATES].type == "sensor_msgs/msg/JointState"
    [offer] = info.topics[JOINT_STATES].offered_qos_profiles
    assert (offer["reliability"], offer["durability"]) == ("reliable", "volatile")
    # Topics outside the graph table are discovered: the recorder's own log, at least.
    assert ROSOUT in info.topics

    recorded = bag.read_bag(output)[JOINT_STATES]
    assert len(recorded) == n
    assert all(same(m, sent) for (_, m), sent in zip(recorded, talker.sent))
    log_times = [t for t, _ in recorded]
    assert info.starting_time_ns == min(t for msgs in bag.read_bag(output).values() for t, _ in msgs)
    assert abs(log_times[0] - time.time_ns()) < 60e9, "log time is wall-clock receive time"
    # The stored bytes are exact CDR: rclpy reads them back as well as mcap_ros2 does.
    raw = raw_messages(output, JOINT_STATES)
    assert all(same(deserialize_message(data, JointState), sent)
               for data, sent in zip(raw, talker.sent))


def test_sigkill_then_repair_recovers_all_but_the_last_second(tmp_path, ros_env, context):
    topic = "/bag_test_kill"
    output, log = tmp_path / "run", tmp_path / "recorder.log"
    talker = Talker(context, topic)
    try:
        # Recording only this topic keeps the killed recorder's readers, which DDS
        # forgets only after a lease, off the topics of the other tests.
        with recorder(ros_env, log, output, f"topics:=['{topic}']") as proc:
            talker.wait_for_recorder()
            start = time.monotonic()
            sent_at = []
            i = 0
            while time.monotonic() - start < 2.2:
                talker.publish(i)
                sent_at.append(time.monotonic())
                i += 1
                time.sleep(0.01)
            killed_at = time.monotonic()
            proc.kill()
            proc.wait(EXIT_TIMEOUT_S)
    finally:
        talker.close()
    assert not (output / "metadata.yaml").exists()

    repaired = subprocess.run([str(BIN / "arm_bag_repair"), str(output)], env=ros_env,
                              capture_output=True, text=True, timeout=60)
    assert repaired.returncode == 0, repaired.stderr
    assert repaired.stdout.startswith("recovered ")

    info = bag.bag_info(output)
    assert set(info.topics) == {topic}, "only the listed topic was recorded"
    recorded = bag.read_bag(output)[topic]
    older = sum(1 for t in sent_at if t < killed_at - 1.2)
    assert older <= len(recorded) <= len(sent_at)
    assert info.topics[topic].message_count == len(recorded)
    assert all(same(m, sent) for (_, m), sent in zip(recorded, talker.sent)), "a gap-free prefix"
    assert all(same(deserialize_message(d, JointState), s)
               for d, s in zip(raw_messages(output, topic), talker.sent))


def test_existing_output_is_refused(tmp_path, ros_env):
    output, log = tmp_path / "run", tmp_path / "recorder.log"
    output.mkdir()
    (output / "keep.txt").write_text("precious")
    with recorder(ros_env, log, output) as proc:
        assert proc.wait(EXIT_TIMEOUT_S) == 2
    text = log.read_text()
    assert "already exists" in text and "overwrite:=true" in text and "Traceback" not in text
    assert sorted(p.name for p in output.iterdir()) == ["keep.txt"]


def test_missing_output_is_refused(tmp_path, ros_env):
    proc = subprocess.run([str(BIN / "bag_recorder")], env=ros_env, capture_output=True,
                          text=True, timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == 2
    assert "'output' is required" in proc.stderr and "Traceback" not in proc.stderr


def test_overwrite_refuses_a_folder_with_a_foreign_file(tmp_path, ros_env):
    output, log = tmp_path / "run", tmp_path / "recorder.log"
    with bag.BagWriter(output):
        pass
    (output / "notes.txt").write_text("precious")
    with recorder(ros_env, log, output, "overwrite:=true") as proc:
        assert proc.wait(EXIT_TIMEOUT_S) == 2
    text = log.read_text()
    assert "not a bag this recorder wrote" in text and "notes.txt" in text and "Traceback" not in text
    assert sorted(p.name for p in output.iterdir()) == ["metadata.yaml", "notes.txt", "run_0.mcap"]


def test_overwrite_replaces_the_folder(tmp_path, ros_env):
    output, log = tmp_path / "run", tmp_path / "recorder.log"
    output.mkdir()
    (output / "run_0.mcap").write_bytes(bag.MCAP_MAGIC)   # what a killed recorder leaves
    with recorder(ros_env, log, output, "overwrite:=true") as proc:
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while "recording to" not in log.read_text():
            assert time.monotonic() < deadline and proc.poll() is None, log.read_text()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(EXIT_TIMEOUT_S) == 0
    assert sorted(p.name for p in output.iterdir()) == ["metadata.yaml", "run_0.mcap"]


def test_qos_conversions():
    offered = offered_qos(qos_profile(DATA_QOS))
    assert (offered.history, offered.depth, offered.reliability, offered.durability,
            offered.liveliness) == ("keep_last", 1000, "reliable", "volatile", "system_default")
    reliable_latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    both = request_matching([reliable_latched, best_effort])
    assert (both.reliability, both.durability) == \
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    latched = request_matching([reliable_latched])
    assert (latched.reliability, latched.durability, latched.depth) == \
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, DATA_QOS.depth)
