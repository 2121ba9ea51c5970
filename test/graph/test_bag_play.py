"""arm_bag_play end to end: a recorded run played back while bag_recorder records the playback.

The re-recorded bag must hold the same messages, byte for byte per topic and
in the same order, with the recorded QoS (the latched /robot_description
matches only a transient-local publisher), on the recorded timing scaled by
--rate. Tolerances, on a loaded 2-CPU machine: after removing the constant
delay (the median), 95 % of the messages arrive within 60 ms of their scheduled
time and the whole playback lasts the recorded span / rate within 10 % + 60 ms.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader

from arm_graph.bag import BagWriter, TopicSpec, mcap_file
from arm_graph.playback import header_stamp_ns, load_playback
from ros_harness import NodeProcess, fresh_domain, node_processes, ros_env, run_on_a_terminal

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

# Topics other live nodes publish on too (the recorder logs to /rosout, every node
# announces its parameters): there the played messages must appear in order among others.
SHARED = ("/rosout", "/parameter_events")
TOL_S = 0.06


def raw_messages(bag) -> dict[str, list[tuple[int, bytes]]]:
    with open(mcap_file(bag), "rb") as f:
        reader = make_reader(f)
        out = {c.topic: [] for c in reader.get_summary().channels.values()}
        for _, c, m in reader.iter_messages(log_time_order=True):
            out[c.topic].append((m.log_time, bytes(m.data)))
    return out


@pytest.fixture(scope="module")
def source_bag(tmp_path_factory):
    """A 1.5 s realtime run (wall-clock paced at 100 Hz, so its recorded timing is regular)."""
    bag = tmp_path_factory.mktemp("play") / "source"
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                        "--scenario", "step", "--controller", "pid", "--mode", "realtime", "--duration", "1.5",
                        "--bag", str(bag), "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return bag


def play_and_record(source, out, *play_args):
    domain = fresh_domain()
    env = ros_env(domain)
    with node_processes() as procs:
        rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={out}"], env)
        procs.append(rec)
        play = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(source), "--wait-for", "1",
                               *play_args], env=env, capture_output=True, text=True, timeout=240)
        assert play.returncode == 0, play.stdout + play.stderr
        time.sleep(0.5)
        assert rec.stop(signal.SIGINT, timeout=30) == 0, rec.output
    return play


def is_subsequence(part, whole) -> bool:
    it = iter(whole)
    return all(any(p == w for w in it) for p in part)


def timing_errors(original, replayed, rate):
    """(scheduled - actual) offsets of every message of the exactly replayed topics, median removed,
    and the (recorded, replayed) span."""
    pairs = []
    for topic, msgs in original.items():
        if topic in SHARED:
            continue
        pairs += [(a[0], b[0]) for a, b in zip(msgs, replayed[topic])]
    rec = np.array([p[0] for p in pairs], dtype=float) / 1e9
    rep = np.array([p[1] for p in pairs], dtype=float) / 1e9
    rec -= rec.min()
    rep -= rep.min()
    err = rep - rec / rate
    return np.abs(err - np.median(err)), rec.max(), rep.max()


@pytest.mark.parametrize("rate", [1.0, 10.0])
def test_playback_is_the_recording_byte_for_byte_on_the_recorded_timing(source_bag, tmp_path, rate):
    out = tmp_path / "replayed"
    play = play_and_record(source_bag, out, "--rate", str(rate))
    assert "published" in play.stderr
    original, replayed = raw_messages(source_bag), raw_messages(out)
    assert len(original["/joint_states"]) >= 140
    for topic, msgs in original.items():
        if topic in SHARED:
            assert is_subsequence([d for _, d in msgs], [d for _, d in replayed[topic]]), topic
        else:
            assert [d for _, d in replayed[topic]] == [d for _, d in msgs], topic
    errors, span_rec, span_rep = timing_errors(original, replayed, rate)
    assert np.percentile(errors, 95) < TOL_S, (np.percentile(errors, 95), rate)
    assert abs(span_rep - span_rec / rate) < 0.1 * span_rec / rate + TOL_S, (span_rec, span_rep, rate)
    # The recorder stores the QoS the player offered: the recorded one.
    from arm_graph.bag import bag_info
    latched = bag_info(out).topics["/robot_description"].offered_qos_profiles
    assert [q["durability"] for q in latched] == ["transient_local"]


def test_sigint_stops_a_looping_player_cleanly(source_bag):
    env = ros_env(fresh_domain())
    proc = subprocess.Popen([sys.executable, "-m", "arm_graph.bag_play_node", str(source_bag), "--loop"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "stopped by SIGINT" in err and "Traceback" not in err


def test_unreadable_bags_are_refused_with_one_line(source_bag, tmp_path):
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    (unfinished / "unfinished_0.mcap").write_bytes(mcap_file(source_bag).read_bytes()[:5000])
    for bag, needle in ((unfinished, "arm_bag_repair"), (tmp_path / "nothing", "no such bag")):
        r = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(bag)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(source_bag), "--topics", "/nope"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "has no topic /nope" in r.stderr and "Traceback" not in r.stderr


def test_window_topics_and_latched_messages(source_bag):
    full = load_playback(source_bag)
    original = raw_messages(source_bag)
    assert len(full.messages) == sum(len(v) for v in original.values())
    assert full.topics["/robot_description"].qos.durability == "transient_local"
    assert full.topics["/joint_states"].qos.reliability == "reliable"
    # --start counts from the bag's first message; the run starts some time after it.
    first = min(t for msgs in original.values() for t, _ in msgs)
    start = (original["/joint_states"][0][0] - first) / 1e9 + 0.3
    part = load_playback(source_bag, topics=["/joint_states"], start=start, duration=0.4)
    states = [m for m in part.messages if m.topic == "/joint_states"]
    begin = first + int(round(start * 1e9))
    expected = [d for t, d in original["/joint_states"] if begin <= t < begin + 400_000_000]
    assert [m.data for m in states] == expected and len(expected) >= 10
    assert all(0 <= m.offset_ns < 0.4e9 for m in part.messages)
    assert set(part.topics) == {"/joint_states", "/clock"}   # --clock (default) keeps /clock
    assert set(load_playback(source_bag, topics=["/joint_states"], clock=False).topics) == {"/joint_states"}
    # A latched topic starting later still delivers its last message(s), at the start.
    after_description = (original["/robot_description"][-1][0] - first) / 1e9 + 0.3
    late = load_playback(source_bag, start=after_description)
    assert late.messages
    at_start = [m for m in late.messages if m.offset_ns == 0]
    assert [m.data for m in at_start if m.topic == "/robot_description"] == \
        [d for _, d in original["/robot_description"]][-1:]
    assert not [m for m in late.messages if m.topic == "/joint_states" and m.offset_ns == 0][1:]


def test_a_bag_without_clock_gets_one_from_the_header_stamps(source_bag, tmp_path):
    info = load_playback(source_bag)
    bag = tmp_path / "noclock"
    with BagWriter(bag) as w:
        t = info.topics["/joint_states"]
        w.add_topic(TopicSpec.for_type("/joint_states", t.type, []))
        for m in info.messages:
            if m.topic == "/joint_states":
                w.write("/joint_states", info.start_ns + m.offset_ns, m.data)
    play = load_playback(bag)
    assert play.synthesized_clock
    stamps = [m.clock_ns for m in play.messages]
    assert stamps == [header_stamp_ns(m.data) for m in play.messages]
    assert stamps[1] - stamps[0] == 10_000_000   # t_k = k T


def test_a_progress_line_shows_on_a_terminal_only(source_bag):
    env = ros_env(fresh_domain())
    args = [sys.executable, "-m", "arm_graph.bag_play_node", str(source_bag), "--rate", "4"]
    code, on_tty = run_on_a_terminal(args, env=env, stdout=False, timeout=60)
    assert code == 0
    assert "\r" in on_tty and " messages" in on_tty and " s (x4)" in on_tty
    piped = subprocess.run(args, env=env, capture_output=True, text=True, timeout=60)
    assert piped.returncode == 0 and "\r" not in piped.stderr and " s (x4)" not in piped.stderr


def test_wait_for_waits_only_on_the_named_topics_and_names_those_lacking(source_bag, tmp_path):
    """A subscriber of /joint_states alone gets the played /joint_states (the player also plays /clock,
    which nobody subscribes to); without --topics the wait is bounded and says which topics lack."""
    env = ros_env(fresh_domain())
    out = tmp_path / "joint_states_only"
    with node_processes() as procs:
        rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={out}", "-p", "topics:=['/joint_states']"], env)
        procs.append(rec)
        named = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(source_bag), "--topics",
                                "/joint_states", "--wait-for", "1", "--rate", "10"],
                               env=env, capture_output=True, text=True, timeout=120)
        assert named.returncode == 0, named.stderr
        # The timeout leaves a fresh player time to discover the recorder's subscription under load
        # (1 s was not always enough on a busy 2-core machine); the other topics never get one.
        every = subprocess.run([sys.executable, "-m", "arm_graph.bag_play_node", str(source_bag), "--wait-for", "1",
                                "--wait-timeout", "8", "--duration", "0.1"],
                               env=env, capture_output=True, text=True, timeout=120)
        assert every.returncode == 0, every.stderr
        time.sleep(0.5)
        assert rec.stop(signal.SIGINT, timeout=30) == 0, rec.output
    waiting = [line for line in named.stderr.splitlines() if "waiting" in line]
    assert all(line.endswith("subscriber(s) on /joint_states") for line in waiting), named.stderr
    original = raw_messages(source_bag)["/joint_states"]
    assert [d for _, d in raw_messages(out)["/joint_states"]][:len(original)] == [d for _, d in original]
    lacking = every.stderr.splitlines()[-2]
    assert lacking.startswith("arm_bag_play: playing after 8 s without 1 subscriber(s) on /arm_run, /arm_status, "
                              "/arm_status/values, /clock"), \
        every.stderr
    assert "/joint_states" not in lacking
