"""Unit tests of arm_graph.bag and arm_graph.bag_repair: bag layout and format, reading, repair."""
from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag
from arm_graph.bag_repair import main as repair_main
from arm_graph.bag_repair import repair
from arm_interfaces.topics import DATA_QOS, JOINT_STATES, LATCHED_QOS, ROBOT_DESCRIPTION

JOINT_STATE = "sensor_msgs/msg/JointState"
STRING = "std_msgs/msg/String"
# Positions whose float64 bits a lossy path would change.
EXACT = [1 / 3, 0.1, math.pi, -0.0, 5e-324, 1e308, 2.0**-1074 * 3, 123456.789e-10]

METADATA_KEYS = ["version", "storage_identifier", "duration", "starting_time", "message_count",
                 "topics_with_message_count", "compression_format", "compression_mode",
                 "relative_file_paths", "files", "custom_data", "ros_distro"]
QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan",
            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def encoder(type_name):
    return serialize_dynamic(type_name, bag.message_definition(type_name))[type_name]


def joint_state(i):
    return encoder(JOINT_STATE)({"name": ["j1", "j2"], "position": [EXACT[i % len(EXACT)], i * 0.5]})


def topic_specs():
    return [bag.TopicSpec.for_type(JOINT_STATES, JOINT_STATE, [bag.OfferedQos.from_table(DATA_QOS)]),
            bag.TopicSpec.for_type(ROBOT_DESCRIPTION, STRING,
                                   [bag.OfferedQos.from_table(LATCHED_QOS)])]


# Log times deliberately not in order: the bag's start is the earliest one.
LOG_TIMES = [1_700_000_000_000_000_500, 1_700_000_000_000_000_100, 1_700_000_000_900_000_000]


@pytest.fixture
def small_bag(tmp_path):
    folder = tmp_path / "run"
    with bag.BagWriter(folder) as writer:
        for spec in topic_specs():
            writer.add_topic(spec)
        for i, t in enumerate(LOG_TIMES):
            writer.write(JOINT_STATES, t, joint_state(i))
        writer.write(ROBOT_DESCRIPTION, LOG_TIMES[0] + 7, encoder(STRING)({"data": "<robot/>"}))
    return folder


def load_metadata(folder):
    return yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_folder_layout(small_bag):
    assert sorted(p.name for p in small_bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]


def test_metadata_has_every_key_jazzy_requires(small_bag):
    info = load_metadata(small_bag)
    assert list(info) == METADATA_KEYS
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["custom_data"] == {}
    assert info["message_count"] == 4
    [file] = info["files"]
    assert list(file) == ["path", "starting_time", "duration", "message_count"]
    assert file["path"] == "run_0.mcap" and file["message_count"] == 4
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    counts = {name: t["message_count"] for name, t in topics.items()}
    assert counts == {JOINT_STATES: 3, ROBOT_DESCRIPTION: 1}
    meta = topics[JOINT_STATES]["topic_metadata"]
    assert list(meta) == ["name", "type", "serialization_format", "offered_qos_profiles",
                          "type_description_hash"]
    assert meta["type"] == JOINT_STATE
    assert meta["serialization_format"] == "cdr"
    assert meta["type_description_hash"] == bag.type_hash(JOINT_STATE)
    assert meta["type_description_hash"].startswith("RIHS01_")


def test_starting_time_is_the_first_log_time(small_bag):
    info = load_metadata(small_bag)
    first, last = min(LOG_TIMES), max(LOG_TIMES)
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first
    assert info["files"][0]["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["files"][0]["duration"]["nanoseconds"] == last - first


def test_qos_is_lowercase_rosbag2_yaml(small_bag):
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]
              for t in load_metadata(small_bag)["topics_with_message_count"]}
    [data] = topics[JOINT_STATES]["offered_qos_profiles"]
    [latched] = topics[ROBOT_DESCRIPTION]["offered_qos_profiles"]
    assert list(data) == QOS_KEYS
    assert (data["history"], data["depth"], data["reliability"], data["durability"]) == \
        ("keep_last", 1000, "reliable", "volatile")
    assert (latched["durability"], latched["depth"]) == ("transient_local", 1)
    assert data["liveliness"] == "automatic"
    assert data["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert data["avoid_ros_namespace_conventions"] is False


def mcap_summary(folder):
    with open(bag.mcap_file(folder), "rb") as f:
        reader = make_reader(f)
        return reader.get_header(), reader.get_summary(), list(reader.iter_metadata())


def test_mcap_profile_schemas_and_channels(small_bag):
    header, summary, _ = mcap_summary(small_bag)
    assert header.profile == "ros2"
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {JOINT_STATE, STRING}
    assert all(s.encoding == "ros2msg" for s in schemas.values())
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        schema = summary.schemas[channel.schema_id]
        assert channel.metadata["topic_type_hash"] == bag.type_hash(schema.name)
    assert summary.statistics.message_count == 4
    assert summary.chunk_indexes, "the summary indexes the chunks"


def test_qos_text_is_the_same_in_channel_and_metadata(small_bag):
    _, summary, _ = mcap_summary(small_bag)
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
              for t in load_metadata(small_bag)["topics_with_message_count"]}
    for channel in summary.channels.values():
        text = channel.metadata["offered_qos_profiles"]
        assert yaml.safe_load(text) == topics[channel.topic]
        assert bag.serialize_qos_profiles(
            [bag.OfferedQos.from_table(DATA_QOS if channel.topic == JOINT_STATES else LATCHED_QOS)]
        ) == text


def test_mcap_carries_the_rosbag2_metadata_record(small_bag):
    _, _, metadata = mcap_summary(small_bag)
    [record] = [m for m in metadata if m.name == "rosbag2"]
    assert yaml.safe_load(record.metadata["serialized_metadata"]) == load_metadata(small_bag)


def msg_text(package, name):
    return (bag.share_dir(package) / "msg" / f"{name}.msg").read_text()


def test_schema_is_msg_text_with_dependencies():
    separator = "\n" + "=" * 80 + "\n"
    blocks = bag.message_definition(JOINT_STATE).split(separator)
    assert blocks[0] == msg_text("sensor_msgs", "JointState")
    assert blocks[1:] == [f"MSG: std_msgs/Header\n{msg_text('std_msgs', 'Header')}",
                          f"MSG: builtin_interfaces/Time\n{msg_text('builtin_interfaces', 'Time')}"]
    # A package-relative field type ("KeyValue[]") is named with its package.
    names = [b.split("\n", 1)[0] for b in
             bag.message_definition("diagnostic_msgs/msg/DiagnosticArray").split(separator)[1:]]
    assert names == ["MSG: diagnostic_msgs/DiagnosticStatus", "MSG: diagnostic_msgs/KeyValue",
                     "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]


def test_read_bag_decodes_float64_exactly(small_bag):
    messages = bag.read_bag(small_bag)
    assert set(messages) == {JOINT_STATES, ROBOT_DESCRIPTION}
    assert [t for t, _ in messages[JOINT_STATES]] == sorted(LOG_TIMES)
    by_time = dict(messages[JOINT_STATES])
    for i, t in enumerate(LOG_TIMES):
        position = by_time[t].position
        assert [p.hex() for p in position] == [EXACT[i].hex(), (i * 0.5).hex()]
    assert messages[ROBOT_DESCRIPTION][0][1].data == "<robot/>"


def test_bag_info(small_bag):
    info = bag.bag_info(small_bag)
    assert info.message_count == 4
    assert info.starting_time_ns == min(LOG_TIMES)
    assert info.duration_ns == max(LOG_TIMES) - min(LOG_TIMES)
    assert info.topics[JOINT_STATES].type == JOINT_STATE
    assert info.topics[JOINT_STATES].message_count == 3
    assert info.files == ["run_0.mcap"]
    assert JOINT_STATES in str(info)


def test_existing_folder_is_refused_unless_overwrite(small_bag):
    with pytest.raises(bag.BagExistsError, match="already exists"):
        bag.BagWriter(small_bag)
    assert bag.bag_info(small_bag).message_count == 4, "a refused bag is left untouched"
    with bag.BagWriter(small_bag, overwrite=True):
        pass
    assert bag.bag_info(small_bag).message_count == 0


def _tree(root):
    """Every path under ``root`` with its bytes (None for a folder): what 'touch nothing' compares."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("make, why", [
    (lambda f: (f.mkdir(), (f / "notes.txt").write_text("precious")), "it holds notes.txt"),
    (lambda f: (f.mkdir(), (f / "run_0.mcap").write_bytes(b"\x89MCAP0\r\n"),
                (f / "notes.txt").write_text("precious")), "it holds notes.txt"),
    (lambda f: f.write_text("a plain file"), "it is not a folder"),
    (lambda f: (f.mkdir(), (f / "sub").mkdir(), (f / "sub" / "x").write_text("x")), "holds the folder sub"),
    (lambda f: (f.mkdir(), (f / "run_0.mcap").write_text("not mcap at all")), "run_0.mcap is not an MCAP file"),
    (lambda f: (f.mkdir(), (f / "metadata.yaml").write_text("shopping: [milk]\n")), "not rosbag2 metadata"),
    (lambda f: (f.parent.joinpath("target").mkdir(), f.symlink_to(f.parent / "target")), "symbolic link"),
])
def test_overwrite_refuses_what_is_not_a_bag_and_touches_nothing(tmp_path, make, why):
    make(tmp_path / "out")
    before = _tree(tmp_path)
    with pytest.raises(bag.NotABagError, match=why):
        bag.BagWriter(tmp_path / "out", overwrite=True)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("where", [".", "..", "repo"])
def test_overwrite_refuses_the_current_directory_and_its_parents(small_bag, tmp_path, monkeypatch, where):
    # Even a folder that looks like a bag: the user's working directory is never removed.
    monkeypatch.chdir(small_bag)
    target = {"." : ".", "..": "..", "repo": str(tmp_path)}[where]
    before = _tree(tmp_path)
    with pytest.raises(bag.NotABagError, match="current directory or one of its parents"):
        bag.BagWriter(target, overwrite=True)
    assert _tree(tmp_path) == before


def test_overwrite_refuses_the_repository_root(tmp_path):
    root = Path(bag.__file__).resolve().parents[1]
    with pytest.raises(bag.NotABagError, match="not a bag this recorder wrote"):
        bag.bag_files(root)
    assert (root / "setup.py").is_file()


def test_overwrite_replaces_a_complete_a_partial_and_an_empty_bag(small_bag, tmp_path):
    # Partial: a killed recorder (no metadata.yaml), a torn metadata write, a killed repair.
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "partial_0.mcap").write_bytes(bag.MCAP_MAGIC + b"torn")
    (partial / "metadata.yaml.tmp").write_text("rosbag2_bagfile_inf")
    staging = partial / ".repair-4242"
    staging.mkdir()
    (staging / "partial_0.mcap").write_bytes(b"")
    (tmp_path / "empty").mkdir()
    for folder in (small_bag, partial, tmp_path / "empty"):
        with bag.BagWriter(folder, overwrite=True):
            pass
        assert sorted(p.name for p in folder.iterdir()) == sorted(["metadata.yaml", f"{folder.name}_0.mcap"])
        assert bag.bag_info(folder).message_count == 0


def test_empty_bag_is_complete(tmp_path):
    with bag.BagWriter(tmp_path / "empty"):
        pass
    info = load_metadata(tmp_path / "empty")
    assert info["message_count"] == 0 and info["topics_with_message_count"] == []
    assert bag.read_bag(tmp_path / "empty") == {}


def crashed_copy(writer, tmp_path, length, name="crashed"):
    """The bag folder a killed recorder would leave: the first ``length`` bytes of its MCAP file."""
    folder = tmp_path / name
    folder.mkdir()
    (folder / f"{name}_0.mcap").write_bytes(writer.mcap_path.read_bytes()[:length])
    return folder


def test_metadata_yaml_is_written_last(tmp_path):
    writer = bag.BagWriter(tmp_path / "run")
    writer.add_topic(topic_specs()[0])
    writer.write(JOINT_STATES, LOG_TIMES[0], joint_state(0))
    writer.sync()
    assert not (tmp_path / "run" / "metadata.yaml").exists()
    # While it is written, a reader is told so (and never advised to repair it).
    for read in (bag.bag_info, bag.read_bag):
        with pytest.raises(bag.BagInUseError, match=f"being recorded right now \\(pid {os.getpid()} ") as e:
            read(tmp_path / "run")
        assert "arm_bag_repair" not in str(e.value)
    writer.close()
    assert bag.bag_info(tmp_path / "run").message_count == 1


@pytest.mark.parametrize("tear, kept", [("none", 20), ("index", 20), ("chunk", 10)])
def test_repair_keeps_every_synced_message(tmp_path, tear, kept):
    writer = bag.BagWriter(tmp_path / "run")
    for spec in topic_specs():
        writer.add_topic(spec)
    t0 = LOG_TIMES[0]
    synced_sizes = []
    for i in range(30):
        writer.write(JOINT_STATES, t0 + i, joint_state(i))
        if i in (9, 19):
            writer.sync()
            synced_sizes.append(writer.mcap_path.stat().st_size)
    # Messages 20..29 are still buffered when the recorder dies. A torn last write
    # damages either the message index after the second chunk or the chunk itself.
    first, second = synced_sizes
    length = {"none": second, "index": second - 1, "chunk": (first + second) // 2}[tear]
    folder = crashed_copy(writer, tmp_path, length)
    writer.close()
    info, found = repair(folder)
    assert found.damage is not None, "a file without footer is reported as damaged"
    assert info.message_count == kept
    positions = [m.position[0] for _, m in bag.read_bag(folder)[JOINT_STATES]]
    assert [p.hex() for p in positions] == [EXACT[i % len(EXACT)].hex() for i in range(kept)]
    metadata = load_metadata(folder)
    assert metadata["starting_time"]["nanoseconds_since_epoch"] == t0
    assert metadata["duration"]["nanoseconds"] == kept - 1
    assert sorted(p.name for p in folder.iterdir()) == ["crashed_0.mcap", "metadata.yaml"]
    # The repaired channel keeps the recorded QoS text and type hash.
    _, summary, _ = mcap_summary(folder)
    channel = next(c for c in summary.channels.values() if c.topic == JOINT_STATES)
    assert channel.metadata["offered_qos_profiles"] == topic_specs()[0].offered_qos_profiles
    assert metadata["topics_with_message_count"][0]["topic_metadata"]["type_description_hash"] \
        == bag.type_hash(JOINT_STATE)


def contents(folder):
    return {topic: [(t, list(m.position) if topic == JOINT_STATES else m.data) for t, m in msgs]
            for topic, msgs in bag.read_bag(folder).items()}


def test_repair_of_a_complete_bag_changes_nothing(small_bag):
    before = contents(small_bag)
    info, found = repair(small_bag / "run_0.mcap")
    assert found.damage is None and info.message_count == 4
    assert contents(small_bag) == before


def test_repair_cli_prints_what_it_recovered(small_bag, capsys):
    assert repair_main([str(small_bag)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("recovered 4 messages on 2 topics")
    assert JOINT_STATES in out


@pytest.mark.parametrize("make", ["missing", "not_mcap", "empty_folder", "empty_file"])
def test_repair_cli_rejects_bad_input(tmp_path, capsys, make):
    target = tmp_path / "input"
    if make == "not_mcap":
        target.write_text("hello, not a bag\n")
    elif make == "empty_folder":
        target.mkdir()
    elif make == "empty_file":
        target.write_bytes(b"")
    assert repair_main([str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arm_bag_repair: ") and err.count("\n") == 1


def test_share_dir_finds_installed_packages():
    assert (bag.share_dir("sensor_msgs") / "msg" / "JointState.msg").is_file()
    with pytest.raises(bag.BagError, match="not installed"):
        bag.share_dir("no_such_package_xyz")
    with pytest.raises(bag.BagError, match="not a message type name"):
        bag.message_definition("JointState")


def test_copy_of_a_finished_bag_reads_the_same(small_bag, tmp_path):
    # A bag folder is self-contained: relative paths only.
    moved = tmp_path / "moved" / "run"
    shutil.copytree(small_bag, moved)
    assert bag.bag_info(moved).message_count == 4
    assert len(bag.read_bag(moved)[JOINT_STATES]) == 3


def test_write_many_writes_the_same_bytes_as_write_one_by_one(tmp_path):
    """The recorder's batches: the same records in the same order, the same syncs, give the same MCAP file
    and metadata.yaml, byte for byte (log times out of order, a topic added between messages)."""
    messages = [(JOINT_STATES, t + k, joint_state(k)) for k in range(40) for t in LOG_TIMES]
    late = (ROBOT_DESCRIPTION, LOG_TIMES[0] + 7, encoder(STRING)({"data": "<robot/>"}))
    specs = topic_specs()
    files = []
    for way in ("one by one", "batched"):
        folder = tmp_path / way.replace(" ", "_") / "run"
        folder.parent.mkdir()
        with bag.BagWriter(folder) as writer:
            writer.add_topic(specs[0])
            for part in (messages[:50], messages[50:]):
                if way == "batched":
                    writer.write_many(part)
                else:
                    for m in part:
                        writer.write(*m)
                writer.sync()
            writer.add_topic(specs[1])
            writer.write_many([late]) if way == "batched" else writer.write(*late)
        files.append(((folder / "run_0.mcap").read_bytes(), (folder / "metadata.yaml").read_text()))
    assert files[0] == files[1]
    assert load_metadata(tmp_path / "batched" / "run")["message_count"] == len(messages) + 1
    with pytest.raises(bag.BagError, match="was not added"):
        with bag.BagWriter(tmp_path / "other") as writer:
            writer.write_many([late])
