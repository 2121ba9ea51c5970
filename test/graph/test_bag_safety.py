"""Recorded data is never destroyed (issue 19): a bag being written owns its folder, another
program's MCAP file is never changed, no tool leaves a complete-looking bag for an incomplete
output, and every bag reader answers bad bytes with one line.

The tests here run no DDS: the "recording" is a :class:`BagWriter` held open by this test
process, which takes the same lock the recorder node takes; the tools run as the user runs
them, as child processes. The recorder node itself is tested in test_bag_safety_ros.py.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag
from arm_graph.bag_repair import repair
from arm_graph.foxglove import write_foxglove_bag
from arm_graph.playback import MAX_DEPTH, PlayQos, load_playback
from arm_interfaces.topics import DATA_QOS, JOINT_STATES

JOINT_STATE = "sensor_msgs/msg/JointState"


def encoder(type_name):
    return serialize_dynamic(type_name, bag.message_definition(type_name))[type_name]


def joint_state(k, names=("joint_1", "joint_2", "joint_3")):
    return encoder(JOINT_STATE)({"header": {"stamp": {"sec": 0, "nanosec": 10_000_000 * k}},
                                 "name": list(names), "position": [0.01 * k] * len(names),
                                 "velocity": [0.0] * len(names), "effort": [0.0] * len(names)})


def js_spec():
    return bag.TopicSpec.for_type(JOINT_STATES, JOINT_STATE, [bag.OfferedQos.from_table(DATA_QOS)])


def tool(*args, timeout=120):
    """Run one of the project's commands as a user does; (exit code, stdout, stderr)."""
    r = subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stdout, r.stderr


def mcap_counts(path) -> int:
    with open(path, "rb") as f:
        return sum(1 for _ in make_reader(f).iter_messages())


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- a bag being written owns its folder ----------------------------------------------------

LIVE_TOOLS = [
    ("repair", ["arm_graph.bag_repair", "{bag}"]),
    ("repair_file", ["arm_graph.bag_repair", "{bag}/live_0.mcap"]),
    ("report", ["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report"]),
    ("foxglove", ["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report2", "--foxglove", "{tmp}/fox"]),
    ("play", ["arm_graph.bag_play_node", "{bag}"]),
    ("play_file", ["arm_graph.bag_play_node", "{bag}/live_0.mcap"]),
    ("overwrite", ["arm_graph.launcher", "--scenario", "step", "--bag", "{bag}", "--overwrite", "--quiet"]),
]


@pytest.mark.slow
def test_every_tool_refuses_a_bag_being_written_and_the_bag_ends_complete(tmp_path):
    folder = tmp_path / "live"
    writer = bag.BagWriter(folder)
    writer.add_topic(js_spec())
    for k in range(50):
        writer.write(JOINT_STATES, 1_000 + k, joint_state(k))
    writer.sync()
    for name, args in LIVE_TOOLS:
        code, out, err = tool(*[a.format(bag=folder, tmp=tmp_path) for a in args])
        assert code == 2, (name, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (name, err)
        assert f"being recorded right now (pid {os.getpid()} holds" in lines[0], (name, err)
        assert "arm_bag_repair" not in lines[0].replace("arm_bag_repair:", ""), (name, err)
        writer.write(JOINT_STATES, 2_000, joint_state(0))   # the recording goes on
        writer.sync()
    assert not (tmp_path / "fox").exists() and not (tmp_path / "report").exists()
    writer.close()
    info = bag.bag_info(folder)
    assert info.message_count == 50 + len(LIVE_TOOLS) == mcap_counts(folder / "live_0.mcap")
    assert sorted(p.name for p in folder.iterdir()) == ["live_0.mcap", "metadata.yaml"], "the lock file is gone"


def test_a_second_writer_and_an_overwrite_are_refused_while_the_first_writes(tmp_path):
    folder = tmp_path / "live"
    with bag.BagWriter(folder) as writer:
        for make in (lambda: bag.BagWriter(folder, overwrite=True), lambda: bag.remove_bag(folder),
                     lambda: bag.bag_files(folder)):
            with pytest.raises(bag.BagInUseError, match=f"pid {os.getpid()}"):
                make()
        assert writer.mcap_path.exists()
    assert bag.bag_info(folder).message_count == 0


@pytest.mark.slow
def test_wait_waits_for_the_recording_to_end(tmp_path):
    folder = tmp_path / "live"
    writer = bag.BagWriter(folder)
    writer.add_topic(js_spec())
    writer.write(JOINT_STATES, 1, joint_state(0))
    writer.sync()
    waiting = subprocess.Popen([sys.executable, "-m", "arm_graph.bag_repair", str(folder), "--wait"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)
    assert waiting.poll() is None, "it waits while the bag is written"
    writer.write(JOINT_STATES, 2, joint_state(1))
    writer.close()
    out, err = waiting.communicate(timeout=60)
    assert waiting.returncode == 0, out + err
    assert "the file was complete and is unchanged" in out
    assert bag.bag_info(folder).message_count == 2 == mcap_counts(writer.mcap_path)


def test_a_killed_writers_lock_file_does_not_make_the_bag_live(tmp_path):
    folder = tmp_path / "crashed"
    writer = bag.BagWriter(folder)
    writer.add_topic(js_spec())
    writer.write(JOINT_STATES, 1, joint_state(0))
    writer.sync()
    # What SIGKILL leaves: the file as synced, the lock file, and no one holding the lock.
    crashed = tmp_path / "copy"
    shutil.copytree(folder, crashed)
    writer.close()
    assert (crashed / bag.LOCK_FILE).exists() and bag.live_writer(crashed) is None
    err = pytest.raises(bag.BagError, bag.read_bag, crashed).value
    assert "run arm_bag_repair" in str(err)
    info, found = repair(crashed)
    assert info.message_count == 1 and found.damage
    assert sorted(p.name for p in crashed.iterdir()) == ["crashed_0.mcap", "metadata.yaml"]


def torn_bag(folder: Path, messages: int) -> None:
    """What a recorder killed after ``messages`` messages leaves: the file as last synced, no
    summary, no metadata.yaml, and a lock file that nobody holds."""
    writer = bag.BagWriter(folder.with_name(folder.name + "_writing"))
    writer.add_topic(js_spec())
    for k in range(messages):
        writer.write(JOINT_STATES, 1_000 + k, joint_state(k % 100))
    writer.sync()
    folder.mkdir()
    shutil.copy(writer.mcap_path, folder / f"{folder.name}_0.mcap")
    (folder / bag.LOCK_FILE).write_text("1 record\n")
    writer.abort()


def _stopped_holding_the_lock(folder: Path, pristine: Path, tries: int = 5):
    """A real arm_bag_repair of ``folder`` stopped (SIGSTOP) while it holds the bag's lock: it
    is caught by its pid in the lock file. A repair that finished before it could be caught is
    run again on a fresh copy of ``pristine``; one that never holds the lock fails the test."""
    import signal

    for _ in range(tries):
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(pristine, folder)
        proc = subprocess.Popen([sys.executable, "-m", "arm_graph.bag_repair", str(folder)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        mine = f"{proc.pid} repair"
        while proc.poll() is None:
            try:
                held = (folder / bag.LOCK_FILE).read_text().strip() == mine
            except OSError:
                held = False
            if held:
                proc.send_signal(signal.SIGSTOP)
                if (folder / bag.LOCK_FILE).read_text().strip() == mine and proc.poll() is None:
                    return proc
                proc.send_signal(signal.SIGCONT)
        out, err = proc.communicate()
        assert proc.returncode == 0, out + err
    raise AssertionError(f"arm_bag_repair never held {folder / bag.LOCK_FILE} while it ran ({tries} runs)")


OTHER_TOOLS = [
    ("repair", ["arm_graph.bag_repair", "{bag}"]),
    ("repair_file", ["arm_graph.bag_repair", "{bag}/torn_0.mcap"]),
    ("report", ["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report"]),
    ("foxglove", ["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report2", "--foxglove", "{tmp}/fox"]),
    ("play", ["arm_graph.bag_play_node", "{bag}"]),
    ("info", ["arm_graph.bag_info", "{bag}"]),
    ("overwrite", ["arm_graph.launcher", "--scenario", "step", "--bag", "{bag}", "--overwrite", "--quiet"]),
]


@pytest.mark.slow
def test_a_repair_holds_the_bag_for_its_whole_rewrite(tmp_path):
    """Two real repairs of one torn bag at once: while the first rewrites it, the second (and
    every other tool, and a second writer) refuses with one line naming the first, or waits
    for it with --wait; the bag ends with every message it was given."""
    import signal

    messages = 30_000
    pristine = tmp_path / "pristine" / "torn"
    pristine.parent.mkdir()
    torn_bag(pristine, messages)
    folder = tmp_path / "torn"
    first = _stopped_holding_the_lock(folder, pristine)
    try:
        holder = f"being repaired right now (pid {first.pid} holds {folder / bag.LOCK_FILE})"
        for name, args in OTHER_TOOLS:
            code, out, err = tool(*[a.format(bag=folder, tmp=tmp_path) for a in args])
            assert code == 2, (name, out, err)
            lines = err.strip().splitlines()
            assert len(lines) == 1 and holder in lines[0], (name, err)
        with pytest.raises(bag.BagInUseError, match=f"pid {first.pid}"):
            bag.BagWriter(folder, overwrite=True)
        waiting = subprocess.Popen([sys.executable, "-m", "arm_graph.bag_repair", str(folder), "--wait"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert waiting.stderr.readline() == f"waiting for the repair of {folder} (pid {first.pid}) to end\n"
        assert not (tmp_path / "report").exists() and not (tmp_path / "fox").exists()
    finally:
        first.send_signal(signal.SIGCONT)
    out, err = first.communicate(timeout=120)
    assert first.returncode == 0 and f"recovered {messages} messages" in out, out + err
    out, err = waiting.communicate(timeout=120)
    assert waiting.returncode == 0 and "the file was complete and is unchanged" in out, out + err
    assert bag.bag_info(folder).message_count == messages == mcap_counts(folder / "torn_0.mcap")
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml", "torn_0.mcap"], "no lock, no staging file"


# -- another program's files ------------------------------------------------------------------

def write_foreign_mcap(path: Path) -> None:
    """A complete MCAP file as another program writes it: a JSON channel, a schemaless channel,
    an attachment and a metadata record."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="someone-else 1.0")
        schema = w.register_schema("example.Point", "jsonschema",
                                   json.dumps({"type": "object", "properties": {"x": {"type": "number"}}}).encode())
        points = w.register_channel("/points", "json", schema)
        raw = w.register_channel("/raw", "application/octet-stream", 0, {"note": "schemaless"})
        for i in range(5):
            w.add_message(points, 1_000 + i, json.dumps({"x": i}).encode(), 1_000 + i)
            w.add_message(raw, 1_500 + i, bytes([i] * 7), 1_500 + i)
        w.add_attachment(1, 2, "calibration.txt", "text/plain", b"k = 3\n")
        w.add_metadata("device", {"serial": "42"})
        w.finish()


FOREIGN_TOOLS = [
    ["arm_graph.bag_repair", "{bag}"],
    ["arm_graph.bag_repair", "{file}"],
    ["arm_graph.bag_repair", "{bag}", "--wait"],
    ["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report"],
    ["arm_graph.bag_report", "{file}", "--out", "{tmp}/report", "--csv", "--foxglove", "{tmp}/fox"],
    ["arm_graph.bag_play_node", "{bag}"],
    ["arm_graph.bag_play_node", "{file}"],
    ["arm_graph.bag_info", "{bag}"],
    ["arm_graph.bag_info", "{bag}", "--json"],
    ["arm_graph.bag_info", "{file}"],
    ["arm_graph.launcher", "--isolated", "--scenario", "step", "--bag", "{bag}", "--overwrite", "--quiet"],
]


@pytest.mark.parametrize("with_metadata", [False, True], ids=["alone", "with_its_own_metadata_yaml"])
@pytest.mark.slow
def test_another_programs_mcap_is_byte_identical_after_every_tool(tmp_path, with_metadata):
    folder = tmp_path / "foreign"
    folder.mkdir()
    file = folder / "recording.mcap"
    write_foreign_mcap(file)
    if with_metadata:   # metadata.yaml of another tool, which lists another file
        (folder / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
            "version": 5, "relative_file_paths": ["elsewhere_0.db3"], "message_count": 3}}))
    before = snapshot(folder)
    for args in FOREIGN_TOOLS:
        code, out, err = tool(*[a.format(bag=folder, file=file, tmp=tmp_path) for a in args])
        assert code == 2, (args, out, err)
        assert "Traceback" not in err
        assert "run arm_bag_repair" not in out + err, (args, err)
        assert snapshot(folder) == before, args
    # The repair says why it does not touch it.
    code, _, err = tool("arm_graph.bag_repair", str(folder))
    assert ("not written by this project's recorder" in err) or ("not this bag's metadata" in err)
    assert not (tmp_path / "fox").exists()


def test_the_player_says_which_channels_of_a_foreign_file_it_cannot_play(tmp_path):
    file = tmp_path / "x.mcap"
    write_foreign_mcap(file)
    play = load_playback(file)
    assert play.messages == [] and play.topics == {}
    assert set(play.skipped) == {"/points", "/raw"}
    assert "'json'" in play.skipped["/points"] and "without schema" in play.skipped["/raw"]
    code, _, err = tool("arm_graph.bag_play_node", str(file))
    assert code == 2 and "skipping /points: 'json' messages" in err and "skipping /raw" in err, err


def own_bag_with_extras(folder: Path, sync_then_stop=True) -> tuple[bag.BagWriter, int]:
    """A bag of this recorder, with what it never writes itself (schemaless channel, attachment,
    metadata record) added through its MCAP writer; returns (writer, size when last synced)."""
    writer = bag.BagWriter(folder, custom_data={"scenario": "step", "controller": "pid"})
    writer.add_topic(js_spec())
    w = writer._writer
    raw = w.register_channel("/raw", "application/octet-stream", 0, {"note": "schemaless"})
    for k in range(20):
        writer.write(JOINT_STATES, 1_000 + k, joint_state(k))
        w.add_message(raw, 1_000 + k, bytes([k]), 1_000 + k)
    w.add_attachment(1, 2, "notes.txt", "text/plain", b"hello")
    w.add_metadata("operator", {"name": "ada"})
    writer.sync()
    return writer, writer.mcap_path.stat().st_size


def records_of(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        return ({c.topic: (c.message_encoding, c.schema_id, dict(c.metadata)) for c in summary.channels.values()},
                [(a.name, a.data) for a in reader.iter_attachments()],
                {m.name: dict(m.metadata) for m in reader.iter_metadata()},
                sum(1 for _ in reader.iter_messages()))


def test_repair_keeps_every_record_it_does_not_interpret_and_the_custom_data(tmp_path):
    writer, synced = own_bag_with_extras(tmp_path / "run")
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    (crashed / "crashed_0.mcap").write_bytes(writer.mcap_path.read_bytes()[:synced])
    writer.abort()
    info, found = repair(crashed)
    assert found.damage
    channels, attachments, metadata, count = records_of(crashed / "crashed_0.mcap")
    assert count == 40 == info.message_count
    assert channels["/raw"] == ("application/octet-stream", 0, {"note": "schemaless"})
    assert attachments == [("notes.txt", b"hello")]
    assert metadata["operator"] == {"name": "ada"}
    assert bag.read_metadata(crashed)["custom_data"] == {"scenario": "step", "controller": "pid"}


def test_repair_never_changes_a_complete_file_and_keeps_every_file_of_a_bag(tmp_path):
    # Two files of one bag (a split recording), no metadata.yaml: the first complete, the second torn.
    first, _ = own_bag_with_extras(tmp_path / "a")
    first.close()
    second, synced = own_bag_with_extras(tmp_path / "b")
    folder = tmp_path / "split"
    folder.mkdir()
    shutil.copy(first.mcap_path, folder / "split_0.mcap")
    (folder / "split_1.mcap").write_bytes(second.mcap_path.read_bytes()[:synced])
    second.abort()
    complete = (folder / "split_0.mcap").read_bytes()
    info, _ = repair(folder)
    assert (folder / "split_0.mcap").read_bytes() == complete
    assert info.files == ["split_0.mcap", "split_1.mcap"]
    assert info.message_count == 80 == mcap_counts(folder / "split_0.mcap") + mcap_counts(folder / "split_1.mcap")
    assert info.topics[JOINT_STATES].message_count == 40
    # Run again: nothing to do, nothing written.
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.iterdir()}
    code, out, err = tool("arm_graph.bag_repair", str(folder))
    assert code == 0 and "complete and is unchanged" in out, out + err
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.iterdir()} == before


def test_a_complete_file_without_metadata_gets_metadata_and_is_not_rewritten(tmp_path):
    with bag.BagWriter(tmp_path / "run", custom_data={"scenario": "step"}) as writer:
        writer.add_topic(js_spec())
        writer.write(JOINT_STATES, 5, joint_state(0))
    (tmp_path / "run" / "metadata.yaml").unlink()   # killed between the MCAP summary and metadata.yaml
    data = writer.mcap_path.read_bytes()
    info, found = repair(tmp_path / "run")
    assert found.damage is None and info.message_count == 1
    assert writer.mcap_path.read_bytes() == data
    assert bag.read_metadata(tmp_path / "run")["custom_data"] == {"scenario": "step"}


# -- no metadata.yaml for an incomplete output --------------------------------------------------

def test_a_failed_foxglove_export_leaves_no_bag_behind(tmp_path):
    source = tmp_path / "run"
    with bag.BagWriter(source) as writer:
        writer.add_topic(js_spec())
        for k in range(5):
            writer.write(JOINT_STATES, 1_000 + k, joint_state(k))
        # A sample whose joints are not the arm's: the transforms cannot be computed for it.
        writer.write(JOINT_STATES, 2_000, joint_state(5, names=("a", "b", "c")))
    with pytest.raises(bag.BagError, match="cannot export for Foxglove"):
        write_foxglove_bag(source, tmp_path / "fox")
    assert not (tmp_path / "fox").exists()
    # An existing folder that is not the export's own is never removed by a failed export.
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "keep.txt").write_text("mine")
    with pytest.raises(bag.BagError):
        write_foxglove_bag(source, tmp_path / "mine")
    assert (tmp_path / "mine" / "keep.txt").read_text() == "mine"


def test_a_writer_that_fails_part_way_writes_no_metadata(tmp_path):
    with pytest.raises(RuntimeError):
        with bag.BagWriter(tmp_path / "run") as writer:
            writer.add_topic(js_spec())
            writer.write(JOINT_STATES, 1, joint_state(0))
            raise RuntimeError("the export's computation failed")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["run_0.mcap"]
    assert repair(tmp_path / "run")[0].message_count == 1


# -- a full disk --------------------------------------------------------------------------------

@pytest.fixture
def small_disk(tmp_path):
    """A 512 KiB tmpfs mounted for the test (the tests run as root) and unmounted after it."""
    mount = tmp_path / "small_disk"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mount)], check=True)
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=True)


def test_a_full_disk_closes_the_bag_as_it_stands_and_says_so(small_disk, tmp_path):
    writer = bag.BagWriter(small_disk / "run")
    writer.add_topic(js_spec())
    big = encoder(JOINT_STATE)({"name": ["x" * 20_000]})
    with pytest.raises(bag.DiskFullError) as e:
        for k in range(1_000):
            writer.write(JOINT_STATES, 1_000 + k, big)
            if k % 5 == 4:
                writer.sync()
    message = str(e.value)
    assert message.startswith(f"disk full: bag {small_disk / 'run'} closed as it stands")
    assert "\n" not in message and "arm_bag_repair" in message
    assert sorted(p.name for p in (small_disk / "run").iterdir()) == ["run_0.mcap"], "no metadata.yaml, no lock"
    with pytest.raises(bag.BagError, match="closed"):
        writer.write(JOINT_STATES, 1, big)
    writer.close()   # nothing more happens
    shutil.copytree(small_disk / "run", tmp_path / "run")
    info, found = repair(tmp_path / "run")
    assert found.damage and info.message_count >= 5


# -- bag readers answer bad bytes with one line -------------------------------------------------

@pytest.fixture(scope="module")
def good_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("good") / "run"
    with bag.BagWriter(folder) as writer:
        writer.add_topic(js_spec())
        for k in range(30):
            writer.write(JOINT_STATES, 1_000 + k, joint_state(k))
            if k % 10 == 9:
                writer.sync()
    return folder


def readers(folder: Path):
    yield lambda: bag.bag_info(folder)
    yield lambda: bag.read_bag(folder)
    yield lambda: load_playback(folder)
    yield lambda: load_playback(folder / "run_0.mcap")


def _only_bag_errors(folder: Path) -> None:
    for read in readers(folder):
        try:
            read()
        except (bag.BagError, ValueError) as e:
            assert "\n" not in str(e), str(e)


yaml_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner,
                                                                                        max_size=4), max_leaves=12)


@settings(max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.one_of(
    st.binary(max_size=300),
    st.text(max_size=300).map(str.encode),
    yaml_values.map(lambda v: yaml.safe_dump({"rosbag2_bagfile_information": v}).encode()),
    st.dictionaries(st.sampled_from(["version", "relative_file_paths", "files", "message_count", "duration",
                                     "starting_time", "topics_with_message_count", "custom_data"]),
                    yaml_values, max_size=8).map(lambda v: yaml.safe_dump({"rosbag2_bagfile_information": v}).encode()),
    st.lists(st.sampled_from(["run_0.mcap", "../x.mcap", "/etc/passwd", "missing_0.mcap", "", "."]),
             max_size=3).map(lambda files: yaml.safe_dump({"rosbag2_bagfile_information": {
                 "relative_file_paths": files, "topics_with_message_count": [], "message_count": 1}}).encode()),
))
@pytest.mark.slow
def test_any_metadata_yaml_is_read_or_refused_with_one_line(good_bag, tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("meta") / "run"
    shutil.copytree(good_bag, folder)
    (folder / "metadata.yaml").write_bytes(text)
    _only_bag_errors(folder)


@settings(max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
@pytest.mark.slow
def test_truncated_or_garbled_mcap_bytes_are_read_or_refused_with_one_line(good_bag, tmp_path_factory, data):
    original = (good_bag / "run_0.mcap").read_bytes()
    cut = data.draw(st.integers(0, len(original)))
    damaged = bytearray(original[:cut])
    for _ in range(data.draw(st.integers(0, 4))):
        if damaged:
            at = data.draw(st.integers(0, len(damaged) - 1))
            damaged[at] = data.draw(st.integers(0, 255))
    folder = tmp_path_factory.mktemp("mcap") / "run"
    shutil.copytree(good_bag, folder)
    (folder / "run_0.mcap").write_bytes(bytes(damaged))
    _only_bag_errors(folder)
    (folder / "metadata.yaml").unlink()
    try:
        info, _ = repair(folder)   # a torn file of this recorder comes back complete
        assert info.message_count == mcap_counts(folder / "run_0.mcap")
    except bag.BagError as e:
        assert "\n" not in str(e)


@pytest.mark.parametrize("offers, depth", [
    ("- {reliability: reliable, durability: volatile, depth: 1000000000000}", MAX_DEPTH),
    ("- {reliability: reliable, depth: lots}", 1),
    ("[1, 2, {depth: 7}]", 7),
    ("{not: a list}", PlayQos().depth),
    (": : garbage [", PlayQos().depth),
])
def test_offered_qos_from_a_bag_is_bounded(offers, depth):
    assert PlayQos.from_offers(offers).depth == depth


@pytest.mark.parametrize("args, says", [
    (["--start", "inf"], "--start"), (["--start", "nan"], "--start"), (["--duration", "inf"], "--duration"),
    # finite, but not as nanoseconds of log time (an OverflowError traceback)
    (["--start", "1e308"], "--start"), (["--duration", "1e308"], "--duration"),
])
def test_player_refuses_infinite_windows(good_bag, args, says):
    code, out, err = tool("arm_graph.bag_play_node", str(good_bag), *args)
    # argparse's usage, then one error line.
    assert code == 2 and err.strip().splitlines()[-1].startswith(f"arm_bag_play: error: {says} must be"), err
    assert "Traceback" not in err


# -- messages ------------------------------------------------------------------------------------

@pytest.mark.parametrize("tail, line", [
    # A crash: the exception, not rcutils' warning after it.
    (["[INFO] [1.0] [joint_1_controller]: started", "Traceback (most recent call last):",
      '  File "x.py", line 3, in on_sample', "    points[0]", "IndexError: list index out of range",
      "[WARN] [1.1] [rcl]: Error occurred at: ./src/rcl/node.c:42"], "IndexError: list index out of range"),
    # The node's own refusal.
    (["[INFO] [1.0] [arm_sim]: x", "error: parameter 'duration' must be in 0..3600"],
     "error: parameter 'duration' must be in 0..3600"),
    (["[INFO] [1.0] [n]: 0 errors so far", "[ERROR] [1.2] [n]: lost the simulator"],
     "[ERROR] [1.2] [n]: lost the simulator"),
    (["[INFO] [1.0] [n]: 0 errors so far", "[INFO] [1.0] [n]: spinning"], ""),
])
def test_the_launcher_quotes_the_nodes_own_error(tail, line):
    from arm_graph.launcher import node_error_line

    assert node_error_line(tail) == line


def test_the_launcher_names_the_signal_that_killed_a_node():
    from arm_graph.launcher import NodeSpec, _exit_report

    class Killed:
        spec = NodeSpec("joint_2_controller", "m", "e")
        stuck = ""
        tail = ["[INFO] [1.0] [joint_2_controller]: joined the run"]

        class proc:
            returncode = -9

    assert _exit_report(Killed, True) == "node /joint_2_controller was killed by SIGKILL before the run ended"


def test_plot_path_in_the_bag_is_refused(tmp_path):
    for plot in (tmp_path / "b", tmp_path / "b" / "plot.png"):
        code, out, err = tool("arm_graph.launcher", "--bag", str(tmp_path / "b"), "--plot", str(plot))
        assert code == 2 and "--plot" in err and "bag" in err, err
        assert not (tmp_path / "b").exists()


def test_report_out_in_the_bag_is_refused(good_bag):
    for out in (good_bag, good_bag / "report"):
        before = snapshot(good_bag)
        code, _, err = tool("arm_graph.bag_report", str(good_bag), "--out", str(out))
        assert code == 2 and len(err.strip().splitlines()) == 1 and "--out" in err, err
        assert snapshot(good_bag) == before


@pytest.mark.slow
def test_a_report_whose_metrics_are_not_numbers_warns_and_exits_1(good_bag, tmp_path):
    # /joint_states only: no /reference to compute the errors from.
    code, out, err = tool("arm_graph.bag_report", str(good_bag), "--out", str(tmp_path / "r"))
    assert code == 1, out + err
    assert "rms_ee_error" in err and "not a number (NaN)" in err, err
    assert (tmp_path / "r" / "run" / "metrics.json").is_file()


def test_bytes_that_are_no_message_of_their_topic_are_left_out_counted_and_the_rest_is_read(tmp_path):
    """Anybody on the domain may publish any bytes on a topic, and the recorder keeps what it was
    sent: one such message used to make the whole bag unreadable by every tool. The Foxglove copy
    keeps it as it is, as it keeps every message."""
    folder = tmp_path / "bag"
    no_joint_state = b"\x00\x01\x00\x00" + bytes(8) + b"\xff" * 8   # a frame id of 4 GB
    with bag.BagWriter(folder) as writer:
        writer.add_topic(js_spec())
        writer.write(JOINT_STATES, 1_000, joint_state(0))
        writer.write(JOINT_STATES, 2_000, no_joint_state)
        writer.write(JOINT_STATES, 3_000, joint_state(2))
    copy = write_foxglove_bag(folder, tmp_path / "fox")
    assert copy.topics[JOINT_STATES].message_count == 3
    with open(bag.mcap_file(tmp_path / "fox"), "rb") as f:
        assert no_joint_state in [m.data for _, c, m in make_reader(f).iter_messages() if c.topic == JOINT_STATES]
    got = bag.read_bag(folder)
    assert [t for t, _ in got[JOINT_STATES]] == [1_000, 3_000]
    assert got[JOINT_STATES][1][1].position == [0.02] * 3
    assert got.undecodable == {JOINT_STATES: 1}
    assert got.undecodable_line() == (f"left out 1 message(s) whose bytes do not decode as their topic's type: "
                                      f"1 on {JOINT_STATES}")
