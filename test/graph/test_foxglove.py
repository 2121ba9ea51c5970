"""The Foxglove copy of a bag, read back by an independent reader, played, and the shipped layout.

/transforms is decoded with the standard geometry_msgs/TransformStamped definition
(written out below, not the file's schema) by mcap_ros2's decoder, and the
transforms are compared with the plant model's forward kinematics (Pinocchio
in stanford_arm_sim/arm.py, and the closed-form kinematics) at sampled k.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from arm_graph.bag import bag_info, mcap_file, read_bag, type_hash
from arm_graph.bag_analysis import controller_layouts
from arm_interfaces.diagnostics import MracDiagnostics
from arm_graph.sim_time import starts_with_header
from ros_harness import fresh_domain, ros_env
from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.kinematics import forward_position

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

REPO = Path(__file__).resolve().parents[2]
SEP = "=" * 80
# geometry_msgs/msg/TransformStamped and its dependencies as ROS 2 Jazzy defines them (fields only).
STANDARD_TRANSFORM_STAMPED = "\n".join([
    "std_msgs/Header header", "string child_frame_id", "Transform transform", SEP, "MSG: std_msgs/Header",
    "builtin_interfaces/Time stamp", "string frame_id", SEP, "MSG: builtin_interfaces/Time", "int32 sec",
    "uint32 nanosec", SEP, "MSG: geometry_msgs/Transform", "Vector3 translation", "Quaternion rotation", SEP,
    "MSG: geometry_msgs/Vector3", "float64 x", "float64 y", "float64 z", SEP, "MSG: geometry_msgs/Quaternion",
    "float64 x 0", "float64 y 0", "float64 z 0", "float64 w 1", ""])
TF, TF_STATIC = "/transforms", "/transforms_static"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("foxglove")
    bag, fox = tmp / "run", tmp / "run_foxglove"
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                        "--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules",
                        "--duration", "0.5", "--drop-late-events", "--bag", str(bag), "--quiet",
                        # Wall-clock log times, so that the /tf stamps (simulated time) can be told from them.
                        "--no-use-sim-time"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(bag), "--out", str(tmp / "report"),
                        "--foxglove", str(fox)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return bag, fox


def _matrix(t) -> np.ndarray:
    """The 4x4 homogeneous matrix of a decoded geometry_msgs/Transform."""
    x, y, z, w = t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return m


def test_transforms_decode_with_the_standard_definition_and_equal_forward_kinematics(exported):
    bag, fox = exported
    decoder = DecoderFactory().decoder_for("cdr", Schema(id=1, name="geometry_msgs/msg/TransformStamped",
                                                         encoding="ros2msg", data=STANDARD_TRANSFORM_STAMPED.encode()))
    by_time, static = {}, []
    with open(mcap_file(fox), "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=[TF, TF_STATIC], log_time_order=True):
            if channel.topic == TF:
                by_time.setdefault(message.log_time, []).append(decoder(message.data))
            else:
                static.append(decoder(message.data))
    tf = sorted(by_time.items())
    assert len(static) == 3   # the fixed DH offsets, one message each
    fixed = {t.child_frame_id: (t.header.frame_id, _matrix(t.transform)) for t in static}
    states = {}
    for log_time, js in read_bag(bag)["/joint_states"]:
        states.setdefault(js.header.stamp.sec * 10**9 + js.header.stamp.nanosec, (log_time, js))
    samples = sorted(states)
    assert len(tf) == len(samples) == 51
    # Each transform: the header stamp of the /joint_states it is computed from, at that message's log time.
    for (log_time, msgs), k_ns in zip(tf, samples):
        assert log_time == states[k_ns][0] and log_time > 10**18   # wall clock: not the stamp
        assert {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in msgs} == {k_ns}
    assert {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in static} == {samples[0]}
    arm = StanfordArm(3)
    for k in (0, 17, 33, 50):
        log_time, js = states[samples[k]]
        _, msgs = tf[k]
        moving = {t.child_frame_id: (t.header.frame_id, _matrix(t.transform)) for t in msgs}
        frames = {**fixed, **moving}
        assert set(moving) == {"link_1_joint", "link_2_joint", "link_3_joint"}
        q = np.array(js.position)
        pin.framesForwardKinematics(arm.model, arm.data, q)
        for i in (1, 2, 3):
            chain, frame = np.eye(4), f"link_{i}"
            while frame != "base_link":
                parent, m = frames[frame]
                chain, frame = m @ chain, parent
            expected = arm.data.oMf[arm.model.getFrameId(f"link_{i}")].homogeneous
            np.testing.assert_allclose(chain, expected, atol=1e-12, rtol=0)
        np.testing.assert_allclose(chain[:3, 3], arm.tool_position(q), atol=1e-12, rtol=0)
        np.testing.assert_allclose(chain[:3, 3], forward_position(q), atol=1e-9, rtol=0)


def test_the_copy_is_a_consistent_rosbag2_bag_holding_every_original_message(exported):
    bag, fox = exported
    info = bag_info(fox)
    original = bag_info(bag)
    counts = {}
    with open(mcap_file(fox), "rb") as f:
        reader = make_reader(f)
        raw = {}
        for _, channel, message in reader.iter_messages(log_time_order=True):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            raw.setdefault(channel.topic, []).append(bytes(message.data))
        summary = reader.get_summary()
    # A topic the recorder added but got no message on is listed with 0, in both.
    counts.update({c.topic: 0 for c in summary.channels.values() if c.topic not in counts})
    assert {t: i.message_count for t, i in info.topics.items()} == counts
    assert info.message_count == sum(counts.values()) == original.message_count + counts[TF] \
        + counts[TF_STATIC] + counts["/tracking_error"]
    assert info.duration_ns == original.duration_ns and info.starting_time_ns == original.starting_time_ns
    assert info.topics[TF].type == info.topics[TF_STATIC].type == "geometry_msgs/msg/TransformStamped"
    assert [(q["durability"], q["depth"]) for q in info.topics[TF_STATIC].offered_qos_profiles] == \
        [("transient_local", 3)]
    hashes = {c.topic: c.metadata["topic_type_hash"] for c in summary.channels.values()}
    assert hashes[TF] == hashes[TF_STATIC] == type_hash("geometry_msgs/msg/TransformStamped")
    with open(mcap_file(bag), "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            raw[channel.topic].remove(bytes(message.data))   # every original message, byte for byte
    assert {t for t, left in raw.items() if left} == {TF, TF_STATIC, "/tracking_error"}
    assert info.topics.keys() - original.topics.keys() == {TF, TF_STATIC, "/tracking_error"}
    # y_d - y per sample, for the layout's error plots.
    copy = read_bag(fox)
    ref = {m.header.stamp.nanosec + 10**9 * m.header.stamp.sec: m.points[0].positions for _, m in copy["/reference"]}
    for _, e in copy["/tracking_error"][::10]:
        js = next(m for _, m in copy["/joint_states"] if m.header.stamp == e.header.stamp)
        k = e.header.stamp.nanosec + 10**9 * e.header.stamp.sec
        assert list(e.position) == [a - b for a, b in zip(ref[k], js.position)]


def variant_index(bag_path, joint: str) -> int:
    """Where the variant is in ``joint``'s controller values, by the layout the bag holds."""
    return controller_layouts(read_bag(bag_path))[f"{joint}_controller"].names.index("variant")


def test_the_layout_shows_every_joint_and_reads_only_topics_of_the_copy(exported):
    _, fox = exported
    layout = json.loads((REPO / "foxglove" / "nn_arm_control.json").read_text())
    panels = layout["configById"]
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    paths += [c[key] for c in panels.values() for key in ("topicPath", "topicToRender") if key in c]
    topics = set(bag_info(fox).topics)
    used = {re.match(r"(/[\w/]+?)(?=\.|\{|$)", p).group(1) for p in paths}
    assert used <= topics, used - topics
    assert {"/joint_states", "/reference", "/tracking_error", "/arm_status", "/arm_status/values",
            "/supervisor/decisions", "/joint_1_controller/status/values"} <= used
    assert "/arm_status/values.data[1]" in paths and "/arm_status/values.data[2]" in paths   # power, load
    for i, j in enumerate(("joint_1", "joint_2", "joint_3")):
        assert f"/joint_states.position[{i}]" in paths and f"/reference.points[0].positions[{i}]" in paths
        assert f"/tracking_error.position[{i}]" in paths and f"/joint_states.effort[{i}]" in paths
        assert f"/{j}_controller/status/values.data[{variant_index(fox, j)}]" in paths
        # And every field of its record, each by its index in the bag's layout.
        status_layout = controller_layouts(read_bag(fox))[f"{j}_controller"]
        for name in MracDiagnostics.names():
            assert f"/{j}_controller/status/values.data[{status_layout.names.index(name)}]" in paths, (j, name)
        assert f'/supervisor/decisions.status[:]{{name=="{j}"}}.message' in paths
    # Every plot on the run's own time: the header stamps (t_k = k T), not when a message was received.
    with open(mcap_file(fox), "rb") as f:
        summary = make_reader(f).get_summary()
    stamped = {c.topic for c in summary.channels.values()
               if starts_with_header(summary.schemas[c.schema_id].data.decode())}
    series = [p for c in panels.values() for p in c.get("paths", [])]
    topic_of = lambda p: re.match(r"(/[\w/]+?)(?=\.|\{|$)", p["value"]).group(1)   # noqa: E731
    # The values topics have no header: on their log time, which in a lockstep bag is their simulated time.
    numbers = lambda p: topic_of(p).endswith("/values")   # noqa: E731
    assert {p["timestampMethod"] for p in series if not numbers(p)} == {"headerStamp"}
    assert {p["timestampMethod"] for p in series if numbers(p)} == {"receiveTime"}
    plotted = {topic_of(p) for p in series if not numbers(p)}
    assert plotted <= stamped, plotted - stamped
    urdf = [c["layers"]["urdf"] for c in panels.values() if "layers" in c]
    assert urdf and urdf[0]["topic"] == "/robot_description"
    # Every panel of the tree is configured, and every configured panel is in the tree.
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)


def test_the_player_plays_every_topic_of_the_copy(exported):
    # The types the project writes are the player's to publish: none is skipped.
    _, fox = exported
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(fox), "--rate", "5"],
                       env=ros_env(fresh_domain()), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "skipping" not in r.stderr, r.stderr
    assert r.stderr.splitlines()[-1] == f"arm_bag_play: published {bag_info(fox).message_count} messages", r.stderr


def test_the_plotjuggler_layout_plots_topics_joints_and_fields_of_the_copy(exported):
    import xml.etree.ElementTree as ET

    _, fox = exported
    root = ET.parse(REPO / "plotjuggler" / "nn_arm_control.xml").getroot()
    curves = [c.get("name") for c in root.iter("curve")]
    copy = read_bag(fox)
    record = defaultdict(set)
    names = list(copy["/joint_states"][0][1].name)
    for curve in curves:
        # PlotJuggler's ROS 2 parser: /<topic>/<joint>/<field> for a JointState, arrays as [i] otherwise.
        match = re.fullmatch(r"(/\w+)/(joint_\d)/(position|velocity|effort)", curve) or \
            re.fullmatch(r"(/reference)/points\[0\]/positions\[(\d)\]", curve)
        if curve.startswith("/arm_status/values/"):   # power and load, by the layout's field order
            assert curve in ("/arm_status/values/data[1]", "/arm_status/values/data[2]") and copy["/arm_status/values"]
            continue
        if "_controller/status/values/" in curve:       # a field of the controller's latched layout
            node = curve.split("/")[1]
            layout = controller_layouts(copy)[node]
            index = int(re.fullmatch(r".*/data\[(\d+)\]", curve).group(1))
            assert 2 <= index < len(layout.names) and copy[curve.rsplit("/", 1)[0]], curve
            record[node].add(layout.names[index])
            continue
        assert match, curve
        topic, which = match.group(1), match.group(2)
        assert topic in copy and copy[topic], curve
        assert (which in names) if which.startswith("joint_") else int(which) < len(names), curve
    assert {c.split("/")[2] for c in curves if c.startswith("/joint_states/")} == set(names)
    assert [t.get("tab_name") for t in root.iter("Tab")] == [*names, "status", "mrac"]
    # Every field of each MRAC joint's record is plotted.
    assert record == {f"{j}_controller": set(MracDiagnostics.names()) for j in names}
    assert {"/arm_status/values/data[1]", "/arm_status/values/data[2]"} <= set(curves)
    assert {f"/{j}_controller/status/values/data[2]" for j in names} <= set(curves)
