"""The lockstep ROS graph against the in-process engine, and the bag's contents.

A lockstep run of the real node graph (separate processes over DDS, recorded
by the bag recorder) must give the same joint trajectory, to floating-point
identity, as ``arm_experiment`` of the same scenario and controller; two
lockstep runs must give the same bag contents; the bag holds every state,
reference and command of the run.
"""
from __future__ import annotations

import json
import subprocess
import sys

from pathlib import Path

import numpy as np
import pytest

from arm_interfaces import topics
from arm_interfaces.diagnostics import DnnDiagnostics
from arm_graph.bag import bag_info, read_bag, read_metadata
from arm_graph.bag_analysis import controller_layouts, controller_values, run_log_from_bag
from arm_graph.run_io import read_run_csv
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.scenario import load_scenario
from ros_harness import fresh_domain

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "0.6"


def _shortened(duration) -> list:
    """``--duration`` (None: the whole scenario, events and all); a shortened run may end
    before some of the scenario's events."""
    return [] if duration is None else ["--duration", duration, "--drop-late-events"]


def _launch(tmp_path, name, scenario, controller, *extra, duration=DURATION):
    bag = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", scenario, "--controller",
                        controller, *_shortened(duration), "--bag", str(bag), "--quiet",
                        "--metrics-out", str(tmp_path / f"{name}.json"),
                        "--isolated", "--domain-id", str(fresh_domain()), *extra], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return bag


def _distinct(entries, key):
    """One message per key. The simulator re-sends a sample whose commands are overdue (a
    stalled process on a busy machine) and the controllers answer it again, so the bag may
    hold a message twice; every copy must be the same message."""
    out = {}
    for _, m in entries:
        k = key(m)
        if k in out:
            assert out[k] == m, f"two different messages for {k}"
        out[k] = m
    return out


def _stamp(m):
    return m.header.stamp.sec, m.header.stamp.nanosec


def _experiment(tmp_path, scenario, controller, *extra, duration=DURATION):
    out = tmp_path / "experiment"
    r = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", scenario, "--controller",
                        controller, *_shortened(duration), "--out", str(out), "--quiet", *extra],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return read_run_csv(out / scenario / controller / "run.csv")


# composite whole (3.6 s): its grasp at 2.4 s and power failure at 3.0 s happen on both sides.
@pytest.mark.parametrize("scenario, controller, duration", [
    ("composite", "pid", None), ("unknown_load", "computed_torque", "1.0"),
    ("dnn_mismatch", "dnn", DURATION), ("vsc_tracking", "vsc", DURATION)])
def test_lockstep_bag_equals_in_process_run_bit_for_bit(tmp_path, scenario, controller, duration):
    bag = _launch(tmp_path, "run", scenario, controller, duration=duration)
    log = run_log_from_bag(bag)
    csv = _experiment(tmp_path, scenario, controller, duration=duration)
    if duration is None or float(duration) > 0.6:
        assert log.load.any() and log.load[0] == 0, "the grasp happened"
    if duration is None:
        assert 0 < (~log.power).sum() <= 5, "the power failure happened"
    for i, j in enumerate(log.joint_names):
        assert np.array_equal(log.position[:, i], csv[f"q_{j}"]), j
        assert np.array_equal(log.velocity[:, i], csv[f"v_{j}"]), j
        assert np.array_equal(log.effort[:, i], csv[f"effort_{j}"]), j
        assert np.array_equal(log.command[:, i], csv[f"command_{j}"], equal_nan=True), j
        assert np.array_equal(log.ref_position[:, i], csv[f"ref_q_{j}"]), j
    assert np.array_equal(log.power, csv["power"]) and np.array_equal(log.load, csv["load"])
    assert log.status == "finished"
    if controller == "dnn":
        # The law's counters reach the status topic (floor hits, equilibrium failures, held commands)
        # and are those of the same law run in process.
        msgs = read_bag(bag)
        layouts = controller_layouts(msgs)
        records = {}
        for j in log.joint_names:
            layout = layouts[f"{j}_controller"]
            assert layout.record == "DnnDiagnostics" and layout.joints == (j,)
            values = controller_values(msgs, f"{j}_controller", layout)
            assert sorted(values) == list(range(round(float(DURATION) / 0.01)))
            # Each sample's command is the one on /joint_commands, bit for bit.
            i = log.joint_names.index(j)
            assert [values[k][1] for k in sorted(values)] == list(log.command[:len(values), i]), j
            records[j] = DnnDiagnostics.from_numbers(layout.record_numbers(values[max(values)]))
        cs = build_controllers("dnn", log.joint_names, 0.01)
        run_closed_loop(load_scenario(scenario), cs, steps=round(float(DURATION) / 0.01))
        for j, c in zip(log.joint_names, cs):
            assert records[j].floor_hits == c.floor_hits, j
            assert records[j].equilibrium_failures == c.model.equilibrium_failures, j


_DYNAMICAL_NN_P = Path(__file__).resolve().parents[2] / "nn_controllers" / "config" / "vsc_nn_p_dyn.json"


@pytest.mark.parametrize("extra", ["", "    gain_source: nn\n    source: nn\n", "    gain_source: oracle\n",
                                   "    gain_source: nn\n    source: nn\n    identifier_inputs: own\n",
                                   f"    gain_source: nn\n    nn_weights: {_DYNAMICAL_NN_P}\n"])
def test_lockstep_adaptive_vsc_equals_in_process_run_bit_for_bit(tmp_path, extra):
    """The adaptive sliding-mode law (phase machine, planned lines, pushes; and with NN_a, NN_b, NN_p)
    on the graph and in process."""
    params = tmp_path / "vsc_adaptive.yaml"
    params.write_text("".join(f"{j}_controller:\n  ros__parameters:\n    adaptive: true\n    c: 0.6\n{extra}"
                              for j in ("joint_1", "joint_2", "joint_3")))
    bag = _launch(tmp_path, "run", "vsc_regulation", "vsc", "--params-file", str(params))
    log = run_log_from_bag(bag)
    csv = _experiment(tmp_path, "vsc_regulation", "vsc", "--params-file", str(params))
    for i, j in enumerate(log.joint_names):
        assert np.array_equal(log.position[:, i], csv[f"q_{j}"]), j
        assert np.array_equal(log.command[:, i], csv[f"command_{j}"], equal_nan=True), j
    assert log.status == "finished"


def test_two_lockstep_runs_record_identical_trajectories(tmp_path):
    a = read_bag(_launch(tmp_path, "a", "composite", "pid", "--composed"))
    b = read_bag(_launch(tmp_path, "b", "composite", "pid"))
    for topic in (topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.REFERENCE):
        key = lambda m: (_stamp(m), tuple(m.name) if hasattr(m, "name") else ())
        da, db = _distinct(a[topic], key), _distinct(b[topic], key)
        assert sorted(da) == sorted(db) and da
        for x, y in ((da[k], db[k]) for k in sorted(da)):
            if topic == topics.REFERENCE:
                assert [p.positions for p in x.points] == [p.positions for p in y.points]
            else:
                assert (list(x.position), list(x.velocity), list(x.effort)) == \
                       (list(y.position), list(y.velocity), list(y.effort))


def test_the_bag_holds_every_message_of_the_run(tmp_path):
    bag = _launch(tmp_path, "count", "power_failure", "pid", duration="1.0")   # the failure at 0.8 s included
    resends = json.loads((tmp_path / "count.json").read_text())["resends"]   # 0 unless a process stalled
    steps = 100
    msgs = read_bag(bag)
    # Each sample once, and once more for each time the simulator re-sent one.
    for topic in (topics.JOINT_STATES, topics.REFERENCE):
        assert len(msgs[topic]) == steps + 1 + resends, topic
        assert len(_distinct(msgs[topic], _stamp)) == steps + 1, topic
    # Every sample's numbers, once per publication; the status text on change, on its
    # heartbeat (every 100 samples at T = 0.01 s) and at the end.
    values = msgs[topics.ARM_VALUES]
    assert len(values) == steps + 1 + resends
    assert sorted({int(m.data[0]) for _, m in values}) == list(range(steps + 1))
    status = sorted({_stamp(m) for _, m in msgs[topics.ARM_STATUS]})
    assert status[0] == (0, 0) and status[-1] == (1, 0) and len(status) < steps // 4, status
    [(_, run)] = msgs[topics.ARM_RUN]
    assert json.loads(run.data)["final_sample"] == steps
    assert len(msgs[topics.CLOCK]) == steps + 1 + resends
    assert len({(m.clock.sec, m.clock.nanosec) for _, m in msgs[topics.CLOCK]}) == steps + 1
    # One command per joint per step (a controller answers a re-sent sample again).
    commands = msgs[topics.JOINT_COMMANDS]
    assert len(_distinct(commands, lambda m: (_stamp(m), tuple(m.name)))) == 3 * steps
    assert 3 * steps <= len(commands) <= 3 * (steps + resends)
    for node in ("joint_1_controller", "joint_2_controller", "joint_3_controller"):
        # Each controller's numbers per sample (again for a re-sent one), its layout once, its text on
        # change, on the heartbeat and for the final sample ("finished").
        values = msgs[topics.controller_values_topic(node)]
        assert sorted({int(m.data[0]) for _, m in values}) == list(range(steps))
        assert steps <= len(values) <= steps + resends
        [(_, layout)] = msgs[topics.controller_layout_topic(node)]
        assert json.loads(layout.data)["record"] == "PidDiagnostics"
        text = sorted(((_stamp(m), m.status[0].message) for _, m in msgs[topics.controller_status_topic(node)]))
        assert text[0] == ((0, 0), "running") and text[-1] == ((1, 0), "finished") and len(text) < steps // 4, text
    assert len(msgs[topics.ROBOT_DESCRIPTION]) == 1
    assert topics.PARAMETER_EVENTS in msgs and topics.ROSOUT in msgs
    meta = read_metadata(bag)
    assert meta["message_count"] == sum(len(v) for v in msgs.values())
    info = bag_info(bag)
    assert info.message_count == meta["message_count"]
