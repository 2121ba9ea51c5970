"""The topic exports' columns (by joint), t (simulated seconds) and units, on a bag written here."""
from __future__ import annotations

import csv

import pandas as pd
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag
from arm_graph.topic_export import export_topics, flat_row, unit_of
from arm_interfaces.topics import CLOCK, DATA_QOS, JOINT_COMMANDS, REFERENCE, ROSOUT

TYPES = {JOINT_COMMANDS: "sensor_msgs/msg/JointState", REFERENCE: "trajectory_msgs/msg/JointTrajectory",
         CLOCK: "rosgraph_msgs/msg/Clock", ROSOUT: "rcl_interfaces/msg/Log"}


def _encode(topic, value):
    t = TYPES[topic]
    return serialize_dynamic(t, bag.message_definition(t))[t](value)


def test_columns_by_joint_t_in_simulated_seconds_and_units(tmp_path):
    folder = tmp_path / "run"
    with bag.BagWriter(folder) as w:   # wall-clock log times, as a realtime bag has
        for topic, t in TYPES.items():
            w.add_topic(bag.TopicSpec.for_type(topic, t, [bag.OfferedQos.from_table(DATA_QOS)]))
        wall = 1_700_000_000 * 10**9
        for k in range(3):
            stamp = {"sec": 0, "nanosec": k * 10_000_000}
            w.write(CLOCK, wall + 100 * k, _encode(CLOCK, {"clock": stamp}))
            # Each controller sends its own joint, in whatever order they come.
            for joint in (("joint_3", "joint_1") if k % 2 else ("joint_1", "joint_3")):
                w.write(JOINT_COMMANDS, wall + 100 * k + 1, _encode(JOINT_COMMANDS, {
                    "header": {"stamp": stamp}, "name": [joint], "effort": [k + int(joint[-1]) / 8]}))
            w.write(REFERENCE, wall + 100 * k + 2, _encode(REFERENCE, {
                "header": {"stamp": stamp}, "joint_names": ["joint_1", "joint_3"],
                "points": [{"positions": [k, -k], "velocities": [1.0, 2.0], "accelerations": [0.0, 0.0]}]}))
            w.write(ROSOUT, wall + 100 * k + 3, _encode(ROSOUT, {"msg": f"sample {k}"}))
    read = bag.read_bag(folder)
    assert set(flat_row(read[REFERENCE][0][1])) >= {"points.0.joint_1.positions", "points.0.joint_3.velocities"}
    assert "joint_names.0" not in flat_row(read[REFERENCE][0][1])
    export_topics(read, tmp_path / "topics")
    with (tmp_path / "topics" / "joint_commands.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["t"], r["joint_1.effort"], r["joint_3.effort"]) for r in rows] == [
        ("0.0", "0.125", ""), ("0.0", "", "0.375"), ("0.01", "", "1.375"), ("0.01", "1.125", ""),
        ("0.02", "2.125", ""), ("0.02", "", "2.375")]
    log = pd.read_parquet(tmp_path / "topics" / "rosout.parquet")
    assert log["t"].tolist() == [0.0, 0.01, 0.02]   # no header: the last /clock before it
    reference = pd.read_parquet(tmp_path / "topics" / "reference.parquet")
    assert reference["points.0.joint_3.positions"].tolist() == [0.0, -1.0, -2.0]
    assert reference.attrs["units"]["points.0.joint_3.positions"] == "m"
    assert reference.attrs["units"]["points.0.joint_1.velocities"] == "rad/s"
    assert reference.attrs["topic"] == REFERENCE
    assert unit_of("joint_2.effort", {"joint_2": "V"}) == "V" and unit_of("status.0.values.power", {}) == ""


def test_the_latched_reference_is_a_row_per_point_not_a_column_per_point(tmp_path):
    """/reference/trajectory holds a whole run (an hour at 100 Hz is 360,001 points): one row per
    point, t its time from the start, the joints' positions, velocities and accelerations as columns
    (a column per point and joint made one row 4 million columns wide)."""
    from arm_interfaces.topics import LATCHED_QOS, REFERENCE_TRAJECTORY

    t = "trajectory_msgs/msg/JointTrajectory"
    folder = tmp_path / "run"
    points = [{"positions": [0.1 * k, 0.5], "velocities": [0.1, 0.0], "accelerations": [0.0, -0.0],
               "time_from_start": {"sec": 0, "nanosec": k * 10_000_000}} for k in range(5)]
    with bag.BagWriter(folder) as w:
        w.add_topic(bag.TopicSpec.for_type(REFERENCE_TRAJECTORY, t, [bag.OfferedQos.from_table(LATCHED_QOS)]))
        w.write(REFERENCE_TRAJECTORY, 1_000, serialize_dynamic(t, bag.message_definition(t))[t](
            {"joint_names": ["joint_1", "joint_3"], "points": points}))
    export_topics(bag.read_bag(folder), tmp_path / "topics")
    table = pd.read_parquet(tmp_path / "topics" / "reference__trajectory.parquet")
    assert list(table.columns) == ["t", "log_time_ns", "point", "joint_1.positions", "joint_3.positions",
                                   "joint_1.velocities", "joint_3.velocities", "joint_1.accelerations",
                                   "joint_3.accelerations"]
    assert table["t"].tolist() == [0.0, 0.01, 0.02, 0.03, 0.04] and table["point"].tolist() == list(range(5))
    assert table["joint_1.positions"].tolist() == [0.1 * k for k in range(5)]
    assert table.attrs["units"]["joint_3.positions"] == "m" and table.attrs["units"]["joint_1.accelerations"] == "rad/s^2"
