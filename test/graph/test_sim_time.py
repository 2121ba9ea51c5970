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


@pytest.mark.ros
def test_a_lockstep_bag_is_logged_on_simulated_time_stepping_by_exactly_t(tmp_path):
    bag = tmp_path / "lockstep"
    _launch(bag, "--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules",
            "--duration", "0.5", "--drop-late-events")
    times, stamps, custom = _log_times(bag)
    assert custom["time_basis"] == "sim_time" and custom["run_status"] == "finished"
    samples = sorted(set(times["/joint_states"]))
    assert samples == [k * T_NS for k in range(51)]   # 0, T, ..., 50 T: steps of exactly T
    assert sorted(set(times["/clock"])) == samples
    for topic in ("/joint_states", "/reference", "/arm_status", "/clock", "/joint_commands",
                  "/joint_2_controller/status", "/supervisor/decisions"):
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
