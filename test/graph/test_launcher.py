"""End-to-end tests of arm_launch: listing, bad arguments, a node that dies, clean runs."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ros_harness import fresh_domain
from stanford_arm_sim.scenario import list_scenarios

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)


def launch(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                           *args],
                          capture_output=True, text=True, timeout=timeout)


def test_list_prints_one_scenario_a_line_name_first():
    r = launch("--list")
    assert r.returncode == 0
    lines = r.stdout.strip().splitlines()
    assert [line.split()[0] for line in lines] == [name for name, _ in list_scenarios()]
    assert "composite" in [line.split()[0] for line in lines]


@pytest.mark.parametrize("args, needle", [
    (["--scenario", "no_such_motion"], "unknown scenario 'no_such_motion'"),
    (["--controller", "no_such_law"], "invalid choice: 'no_such_law'"),
    (["--mode", "sometimes"], "invalid choice: 'sometimes'"),
    (["--duration", "-1"], "--duration must be positive"),
    (["--duration", "abc"], "invalid float value"),
    (["--plot", "x.png"], "--plot needs --bag"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle):
    r = launch(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    errors = [line for line in r.stderr.splitlines() if "error" in line]
    assert len(errors) == 1


def test_a_node_that_dies_stops_the_run_and_is_named(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("joint_2_controller:\n  ros__parameters:\n    kp: -5.0\n")
    r = launch("--scenario", "parabolic", "--params-file", str(params), "--quiet", timeout=120)
    assert r.returncode != 0
    assert "/joint_2_controller exited with code 2" in r.stderr
    assert "Traceback" not in r.stdout + r.stderr


@pytest.mark.parametrize("composed", [False, True])
def test_a_lockstep_run_finishes_and_reports_metrics(tmp_path, composed):
    out = tmp_path / "metrics.json"
    r = launch("--scenario", "step", "--duration", "0.3", "--quiet", "--metrics-out", str(out),
               *(["--composed"] if composed else []))
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads(out.read_text())
    assert m["status"] == "finished" and m["steps"] == 30
    assert m["rejected_commands"] == 0 and m["deadline_misses"] == 0
    assert "end effector: RMS" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def test_a_realtime_run_holds_the_clock_and_reports_misses_and_jitter(tmp_path):
    out = tmp_path / "metrics.json"
    r = launch("--scenario", "step", "--mode", "realtime", "--duration", "0.5", "--quiet", "--metrics-out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads(out.read_text())
    assert m["status"] == "finished" and m["steps"] == 50 and m["mode"] == "realtime"
    # Wall-clock paced: 50 periods of 10 ms cannot take less than ~0.49 s.
    assert m["wall_time"] >= 0.49
    assert m["deadline_misses"] >= 0 and m["period_jitter_p99"] >= 0
    assert "period jitter p99" in r.stdout


def test_no_node_outlives_a_killed_launcher(tmp_path):
    import os
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                             "--scenario", "composite", "--duration", "60", "--mode", "realtime"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    children = []
    deadline = time.monotonic() + 60
    while len(children) < 4 and time.monotonic() < deadline:   # three controllers and the simulator
        out = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout
        children = [int(p) for p in out.split()]
        time.sleep(0.2)
    assert len(children) >= 4, "the nodes did not start"
    proc.kill()
    proc.communicate()
    deadline = time.monotonic() + 20
    alive = children
    while alive and time.monotonic() < deadline:
        alive = [p for p in alive if os.path.exists(f"/proc/{p}") and
                 open(f"/proc/{p}/stat").read().split()[2] != "Z"]
        time.sleep(0.2)
    for p in alive:
        os.kill(p, signal.SIGKILL)
    assert not alive, f"nodes {alive} outlived the launcher"
