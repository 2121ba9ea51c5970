"""Bags with zstd chunk compression (``--compress zstd``): a killed recorder's zstd bag is repaired as an
uncompressed one, and an unknown compression is refused."""
from __future__ import annotations

import pytest
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag
from arm_graph.bag_repair import repair
from arm_interfaces.topics import DATA_QOS, JOINT_STATES

JOINT_STATE = "sensor_msgs/msg/JointState"


def _state(i: int) -> bytes:
    encode = serialize_dynamic(JOINT_STATE, bag.message_definition(JOINT_STATE))[JOINT_STATE]
    return encode({"name": ["j1"], "position": [i / 7]})


def test_a_killed_recorders_zstd_bag_keeps_every_synced_message(tmp_path):
    writer = bag.BagWriter(tmp_path / "run", compression="zstd")
    writer.add_topic(bag.TopicSpec.for_type(JOINT_STATES, JOINT_STATE, [bag.OfferedQos.from_table(DATA_QOS)]))
    for i in range(30):
        writer.write(JOINT_STATES, 10**9 + i, _state(i))
        if i == 19:
            writer.sync()
            synced = writer.mcap_path.stat().st_size
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    (crashed / "crashed_0.mcap").write_bytes(writer.mcap_path.read_bytes()[:synced])   # as the kill left it
    writer.close()
    info, _ = repair(crashed)
    assert info.message_count == 20
    assert [m.position[0] for _, m in bag.read_bag(crashed)[JOINT_STATES]] == [i / 7 for i in range(20)]


def test_an_unknown_compression_is_refused_before_anything_is_created(tmp_path):
    with pytest.raises(bag.BagError, match="unknown chunk compression 'lz5'"):
        bag.BagWriter(tmp_path / "run", compression="lz5")
    assert not (tmp_path / "run").exists()
