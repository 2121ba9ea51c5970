"""The recorder's log times on simulated time (lockstep default) or wall-clock receive time (realtime),
read back by an independent reader (rosbags, from the bag's own message definitions)."""
from __future__ import annotations

import struct
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from arm_graph.sim_time import MAX_LEAD_NS, SimLogTime
from ros_harness import fresh_domain

T_NS = 10_000_000


def _cdr_time(ns: int) -> bytes:
    """A CDR little-endian message whose first field is a builtin Time (Clock, or a Header's stamp)."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", *divmod(ns, 1_000_000_000)) + b"\x00" * 8


def test_clock_then_stamps_then_the_last_clock_for_the_rest():
    s = SimLogTime()
    assert s.log_time("/parameter_events", _cdr_time(123), stamped=False) == 0   # before any /clock
    assert s.log_time("/clock", _cdr_time(3 * T_NS), stamped=False) == 3 * T_NS
    # A sample's message taken before its /clock: its own stamp, not the clock of the sample before.
    assert s.log_time("/joint_states", _cdr_time(4 * T_NS), stamped=True) == 4 * T_NS
    assert s.log_time("/rosout", _cdr_time(1_500_000_000 * 10**9), stamped=False) == 3 * T_NS
    # A stamp from another clock (seconds since 1970) is not taken for simulated time.
    assert s.log_time("/joint_states", _cdr_time(1_700_000_000 * 10**9), stamped=True) == 3 * T_NS
    assert s.log_time("/joint_states", _cdr_time(3 * T_NS + MAX_LEAD_NS + 1), stamped=True) == 3 * T_NS
    # A rare topic taken far ahead of the /clock backlog (seen: 118 samples, the final /arm_status of a
    # loaded run) still gets its own stamp.
    assert s.log_time("/arm_status", _cdr_time(3 * T_NS + 118 * T_NS), stamped=True) == 121 * T_NS
    # A late /clock does not turn the recorder's clock back.
    assert s.log_time("/clock", _cdr_time(T_NS), stamped=False) == T_NS
    assert s.log_time("/robot_description", b"\x00\x01\x00\x00", stamped=False) == 3 * T_NS


def _launch(bag: Path, *args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                        "--bag", str(bag), "--quiet", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def _log_times(bag: Path) -> tuple[dict, dict, dict]:
    """topic -> log times, topic -> (log time, header stamp) of stamped messages, custom_data."""
    times, stamps = defaultdict(list), defaultdict(list)
    with AnyReader([bag]) as reader:
        for connection, log_time, raw in reader.messages():
            times[connection.topic].append(log_time)
            msg = reader.deserialize(raw, connection.msgtype)
            stamp = msg.clock if connection.topic == "/clock" else getattr(getattr(msg, "header", None), "stamp", None)
            if stamp is not None:
                stamps[connection.topic].append((log_time, stamp.sec * 10**9 + stamp.nanosec))
    custom = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    return times, stamps, custom


RUN = ("--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules", "--duration", "0.5",
       "--drop-late-events")


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory):
    """The same lockstep run recorded uncompressed and with zstd chunk compression."""
    tmp = tmp_path_factory.mktemp("sim_time")
    _launch(tmp / "plain", *RUN)
    _launch(tmp / "zstd", *RUN, "--compress", "zstd")
    return tmp


@pytest.mark.ros
@pytest.mark.parametrize("name", ["plain", "zstd"])
def test_a_lockstep_bag_is_logged_on_simulated_time_stepping_by_exactly_t(lockstep, name):
    bag = lockstep / name
    times, stamps, custom = _log_times(bag)   # rosbags reads the zstd chunks too
    assert custom["time_basis"] == "sim_time" and custom["run_status"] == "finished"
    samples = sorted(set(times["/joint_states"]))
    assert samples == [k * T_NS for k in range(51)]   # 0, T, ..., 50 T: steps of exactly T
    assert sorted(set(times["/clock"])) == samples
    for topic in ("/joint_states", "/reference", "/arm_status", "/clock", "/joint_commands",
                  "/joint_2_controller/status", "/supervisor/decisions", "/supervisor/settled"):
        assert stamps[topic] and all(t == s for t, s in stamps[topic]), topic
    # The rest (parameter events, log lines, the URDF) at the simulated time they came in, on the grid.
    assert all(t % T_NS == 0 and 0 <= t <= samples[-1] for ts in times.values() for t in ts)


@pytest.mark.ros
def test_a_realtime_bag_keeps_wall_clock_receive_times(tmp_path):
    bag = tmp_path / "realtime"
    _launch(bag, "--scenario", "step", "--controller", "pid", "--mode", "realtime", "--duration", "0.2")
    times, stamps, custom = _log_times(bag)
    assert custom["time_basis"] == "receive_time"
    assert all(t > 1_600_000_000 * 10**9 for t in times["/joint_states"])   # seconds since 1970
    assert all(s < 10**9 for _, s in stamps["/joint_states"])              # stamped t_k = k T from 0


@pytest.mark.ros
def test_a_zstd_bag_is_smaller_and_every_tool_reads_it_as_the_uncompressed_one(lockstep, tmp_path):
    from mcap.reader import make_reader

    from arm_graph.bag import mcap_file, read_bag
    from arm_graph.bag_info import describe
    from arm_graph.playback import load_playback

    plain, zstd = lockstep / "plain", lockstep / "zstd"
    with open(mcap_file(zstd), "rb") as f:
        assert {c.compression for c in make_reader(f).get_summary().chunk_indexes} == {"zstd"}
    assert describe(zstd)["compression"] == "zstd" and describe(plain)["compression"] == ""
    assert mcap_file(zstd).stat().st_size < mcap_file(plain).stat().st_size / 2
    # The same messages, byte for byte, per topic (lockstep: the same run).
    a, b = read_bag(plain), read_bag(zstd)
    assert a.keys() == b.keys() and len(a["/joint_states"]) == 51
    assert [m.position for _, m in a["/joint_states"]] == [m.position for _, m in b["/joint_states"]]
    # What the player would publish; /rosout and /parameter_events differ from run to run.
    played = [[(m.offset_ns, m.topic, m.data) for m in load_playback(bag, ["/joint_states", "/reference"]).messages]
              for bag in (plain, zstd)]
    assert played[0] == played[1] and len(played[0]) == 51 * 2 + 51   # /clock comes along
    for name in ("plain", "zstd"):
        r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(lockstep / name), "--out",
                            str(tmp_path / name), "--foxglove", str(tmp_path / f"{name}_foxglove")],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        r = subprocess.run([sys.executable, "-m", "arm_graph.bag_repair", str(lockstep / name)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    assert (tmp_path / "zstd" / "zstd" / "run.csv").read_text() == (tmp_path / "plain" / "plain" / "run.csv").read_text()
    assert read_bag(tmp_path / "zstd_foxglove").keys() == read_bag(tmp_path / "plain_foxglove").keys()
