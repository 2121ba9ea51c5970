"""Issue 19 with real nodes over DDS: the recorder node owns its bag while it records (every
tool pointed at the live bag is refused and the bag ends with every message its metadata.yaml
counts), a full disk stops it with one line and a repairable bag, and the player skips, with
one line each, the channels it cannot publish."""
from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.duration import Duration
from sensor_msgs.msg import JointState

from arm_graph import bag
from arm_graph.bag_repair import repair
from arm_interfaces.ros_qos import qos_profile
from arm_interfaces.topics import DATA_QOS
from ros_harness import fresh_domain, ros_env
from test_bag_safety import LIVE_TOOLS, js_spec, joint_state, mcap_counts, small_disk, tool  # noqa: F401

pytestmark = pytest.mark.ros

TOPIC = "/bag_safety_talk"


class Talker:
    """Publishes JointState on TOPIC from a thread until stopped; counts what it sent."""

    def __init__(self, domain: int, names=("j1",)):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bag_safety_talker", context=self.ctx)
        self.pub = self.node.create_publisher(JointState, TOPIC, qos_profile(DATA_QOS))
        self.names = list(names)
        self.sent = 0
        self._stop = threading.Event()
        self._thread = None

    def wait_for(self, subscribers: int = 1, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while self.pub.get_subscription_count() < subscribers:
            assert time.monotonic() < deadline, "the recorder never subscribed"
            time.sleep(0.05)

    def start(self, period: float = 0.005) -> None:
        def loop():
            while not self._stop.is_set():
                msg = JointState(name=self.names, position=[float(self.sent)] * len(self.names))
                msg.header.stamp.sec = self.sent
                self.pub.publish(msg)
                self.sent += 1
                time.sleep(period)
        self._thread = threading.Thread(target=loop, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join()
        self.pub.wait_for_all_acked(Duration(seconds=10))

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def start_recorder(env, output, log):
    return subprocess.Popen([sys.executable, "-m", "arm_graph.recorder_node", "--ros-args",
                             "-p", f"output:={output}", "-p", f"topics:=['{TOPIC}']"],
                            env=env, stdout=log, stderr=subprocess.STDOUT)


def test_a_live_recording_survives_every_tool_pointed_at_it(tmp_path):
    domain = fresh_domain()
    env = ros_env(domain)
    folder = tmp_path / "live"
    talker = Talker(domain)
    log = open(tmp_path / "recorder.log", "w")
    proc = start_recorder(env, folder, log)
    try:
        talker.wait_for()
        talker.start()
        while not (folder / "live_0.mcap").exists() or (folder / "live_0.mcap").stat().st_size < 2000:
            assert proc.poll() is None, (tmp_path / "recorder.log").read_text()
            time.sleep(0.1)
        for name, args in LIVE_TOOLS:
            code, out, err = tool(*[a.format(bag=folder, tmp=tmp_path) for a in args])
            assert code == 2, (name, out, err)
            [line] = err.strip().splitlines()
            assert f"being recorded right now (pid {proc.pid} holds" in line, (name, line)
        talker.stop()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0, (tmp_path / "recorder.log").read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()
        talker.close()
    info = bag.bag_info(folder)
    assert info.message_count == mcap_counts(folder / "live_0.mcap")
    assert info.topics[TOPIC].message_count == talker.sent > 0
    assert not (tmp_path / "fox").exists() and not (tmp_path / "report").exists()


def test_the_recorder_on_a_full_disk_says_so_and_leaves_a_repairable_bag(small_disk, tmp_path):  # noqa: F811 (the fixture)
    domain = fresh_domain()
    env = ros_env(domain)
    folder = small_disk / "run"
    talker = Talker(domain, names=["x" * 5_000])   # about 250 kB per second: the disk fills at the second sync
    log_path = tmp_path / "recorder.log"
    log = open(log_path, "w")
    proc = start_recorder(env, folder, log)
    try:
        talker.wait_for()
        talker.start(period=0.02)
        code = proc.wait(120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()
        talker._stop.set()
        talker.close()
    text = log_path.read_text()
    assert code == 1, text
    assert "Traceback" not in text and "Error occurred at" not in text and "Exception in" not in text, text
    [line] = [x for x in text.splitlines() if x.startswith("error: ")]
    assert line.startswith(f"error: disk full: bag {folder} closed as it stands"), text
    assert sorted(p.name for p in folder.iterdir()) == ["run_0.mcap"]
    shutil.copytree(folder, tmp_path / "run")
    info, found = repair(tmp_path / "run")
    assert found.damage and info.topics[TOPIC].message_count > 0


def test_the_player_skips_what_it_cannot_publish_with_one_line_each(tmp_path):
    folder = tmp_path / "mixed"
    with bag.BagWriter(folder) as writer:
        huge = "- {history: keep_last, depth: 1000000000000, reliability: reliable, durability: volatile}\n"
        spec = js_spec()
        writer.add_topic(bag.TopicSpec(spec.name, spec.type, huge, spec.type_description_hash, spec.definition))
        writer.add_topic(bag.TopicSpec("/tf", "tf2_msgs/msg/TFMessage", "", "",
                                       "geometry_msgs/TransformStamped[] transforms\n"))
        writer.add_topic(bag.TopicSpec("/odd", "no_such_msgs/msg/Thing", "", "", "int32 a\n"))
        for k in range(20):
            writer.write(spec.name, 1_000_000 * k, joint_state(k))
            writer.write("/tf", 1_000_000 * k + 1, b"\x00\x01\x00\x00\x00\x00\x00\x00")
            writer.write("/odd", 1_000_000 * k + 2, b"\x00\x01\x00\x00\x07\x00\x00\x00")
    env = dict(ros_env(fresh_domain()))
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(folder), "--rate", "10"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stderr.splitlines()
    assert [x for x in lines if x.startswith("arm_bag_play: skipping /tf: no Python module for tf2_msgs/msg/TFMessage")]
    assert [x for x in lines if x.startswith("arm_bag_play: skipping /odd: no Python module for no_such_msgs")]
    assert lines[-1] == "arm_bag_play: published 20 messages", r.stderr
