"""arm_bag_info: what it prints, text and --json, against the bag's metadata.yaml and MCAP file."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag
from arm_graph.bag_info import describe, main
from arm_interfaces.topics import CLOCK, DATA_QOS, JOINT_STATES, LATCHED_QOS, ROBOT_DESCRIPTION

T_NS = 10_000_000
RUN = {"scenario": "composite", "controller": "mrac2", "supervisor": "rules", "mode": "lockstep",
       "control_period": "0.01", "time_basis": "sim_time", "run_status": "finished"}


def _encode(type_name, value):
    return serialize_dynamic(type_name, bag.message_definition(type_name))[type_name](value)


@pytest.fixture(params=["none", "zstd"])
def run_bag(tmp_path, request):
    folder = tmp_path / "run"
    with bag.BagWriter(folder, custom_data=RUN, compression=request.param) as w:
        w.add_topic(bag.TopicSpec.for_type(JOINT_STATES, "sensor_msgs/msg/JointState",
                                           [bag.OfferedQos.from_table(DATA_QOS)]))
        w.add_topic(bag.TopicSpec.for_type(CLOCK, "rosgraph_msgs/msg/Clock", [bag.OfferedQos.from_table(DATA_QOS)]))
        w.add_topic(bag.TopicSpec.for_type(ROBOT_DESCRIPTION, "std_msgs/msg/String",
                                           [bag.OfferedQos.from_table(LATCHED_QOS)]))
        w.write(ROBOT_DESCRIPTION, 0, _encode("std_msgs/msg/String", {"data": "<robot/>"}))
        for k in range(37):
            stamp = {"sec": 0, "nanosec": k * T_NS}
            w.write(CLOCK, k * T_NS, _encode("rosgraph_msgs/msg/Clock", {"clock": stamp}))
            w.write(JOINT_STATES, k * T_NS, _encode("sensor_msgs/msg/JointState",
                                                    {"header": {"stamp": stamp}, "name": ["j"], "position": [k]}))
    return folder, request.param


def test_json_is_the_metadata(run_bag, capsys):
    folder, compression = run_bag
    assert main([str(folder), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert got == describe(folder)
    assert got["files"] == meta["relative_file_paths"] == ["run_0.mcap"]
    assert got["size_bytes"] == (folder / "run_0.mcap").stat().st_size
    assert got["storage_identifier"] == "mcap" and got["compression"] == ("" if compression == "none" else "zstd")
    assert got["duration_ns"] == meta["duration"]["nanoseconds"] == 36 * T_NS
    assert got["starting_time_ns"] == 0 and got["end_time_ns"] == 36 * T_NS
    assert got["message_count"] == meta["message_count"] == 75
    assert {t["name"]: (t["type"], t["message_count"]) for t in got["topics"]} == {
        t["topic_metadata"]["name"]: (t["topic_metadata"]["type"], t["message_count"])
        for t in meta["topics_with_message_count"]}
    latched = next(t for t in got["topics"] if t["name"] == ROBOT_DESCRIPTION)["offered_qos"]
    assert latched == [{"reliability": "reliable", "durability": "transient_local", "history": "keep_last",
                        "depth": 1}]
    assert got["time_basis"] == "sim_time" and got["custom_data"] == meta["custom_data"]
    assert got["run"] == {k: v for k, v in RUN.items() if k != "time_basis"}


def test_text_lists_every_topic_and_the_run(run_bag, capsys):
    folder, compression = run_bag
    assert main([str(folder)]) == 0
    out = capsys.readouterr().out
    assert "Duration:          0.360000000 s" in out
    assert "Time basis:        simulated time" in out and "Start:             0.000000000 s of simulated time" in out
    assert ("zstd chunk compression" in out) == (compression == "zstd")
    assert "Run:               scenario composite, controller mrac2, supervisor rules, mode lockstep, " \
           "control_period 0.01, run_status finished" in out
    lines = [line for line in out.splitlines() if "Topic: " in line]
    assert len(lines) == 3
    assert "Topic: /joint_states" in lines[1] and "Type: sensor_msgs/msg/JointState" in lines[1] \
        and "Count: 37" in lines[1] and "QoS: reliable, volatile, keep_last 1000" in lines[1]


def test_a_path_that_is_not_a_bag_is_one_line_exit_2(tmp_path):
    (tmp_path / "unfinished").mkdir()
    for path in (tmp_path / "missing", tmp_path / "unfinished"):
        r = subprocess.run([sys.executable, "-m", "arm_graph.bag_info", str(path)], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1, r.stderr
        assert r.stderr.startswith("arm_bag_info: error: ")
