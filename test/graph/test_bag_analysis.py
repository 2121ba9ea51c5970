"""run_log_from_bag on a bag that holds messages the simulator did not send (issue 8)."""
from __future__ import annotations

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

from arm_graph import bag, bag_analysis
from arm_graph.bag_analysis import run_log_from_bag
from arm_interfaces.topics import DATA_QOS, JOINT_STATES

JOINT_STATE = "sensor_msgs/msg/JointState"
NAMES = ["joint_1", "joint_2", "joint_3"]
PERIOD_NS = 10_000_000


def _state(k, names=NAMES, n=3, t_ns=None, q=None):
    t_ns = k * PERIOD_NS if t_ns is None else t_ns
    q = [0.1 * k] * n if q is None else q
    return {"header": {"stamp": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}},
            "name": names, "position": q, "velocity": [0.0] * n, "effort": [1.0] * n}


FOREIGN = {   # kind -> the message, written after the simulator's sample 2 .. 6
    "off-grid": _state(2, t_ns=2 * PERIOD_NS + 3_000_000),    # off the sampling grid
    "short": _state(3, names=NAMES[:2], n=2),                  # short arrays
    "mismatched": {**_state(4), "position": [1.0]},           # names and values disagree
    "other-robot": _state(5, names=["wrist_1", "wrist_2", "wrist_3"]),   # another robot's joints
    "second-sample": _state(6, q=[9.0, 9.0, 9.0]),             # a second, different sample 6
}
AFTER = {kind: 2 + i for i, kind in enumerate(FOREIGN)}


def _write(path, foreign: dict):
    """Ten samples of the simulator, sample 6 re-sent unchanged, and ``foreign[k]`` after sample k."""
    encode = serialize_dynamic(JOINT_STATE, bag.message_definition(JOINT_STATE))[JOINT_STATE]
    spec = bag.TopicSpec.for_type(JOINT_STATES, JOINT_STATE, [bag.OfferedQos.from_table(DATA_QOS)])
    with bag.BagWriter(path) as writer:
        writer.add_topic(spec)
        t = 1_700_000_000_000_000_000
        for k in range(10):
            writer.write(JOINT_STATES, t + k, encode(_state(k)))
            if k == 6:
                writer.write(JOINT_STATES, t + k, encode(_state(6)))   # a re-send: the same sample again
            if k in foreign:
                writer.write(JOINT_STATES, t + k, encode(foreign[k]))


def _assert_the_simulators_run(log):
    assert log.joint_names == tuple(NAMES)
    assert log.position.shape == (10, 3)
    np.testing.assert_array_equal(log.position[:, 0], [0.1 * k for k in range(10)])


@pytest.mark.parametrize("kind", sorted(FOREIGN))
def test_one_foreign_joint_state_leaves_the_simulators_run(tmp_path, kind):
    # What --plot reads: each kind alone made run_log_from_bag raise or mix in the foreign values.
    _write(tmp_path / "run", {AFTER[kind]: FOREIGN[kind]})
    _assert_the_simulators_run(run_log_from_bag(tmp_path / "run"))


def test_foreign_joint_states_are_skipped_and_counted(tmp_path):
    _write(tmp_path / "run", {AFTER[kind]: message for kind, message in FOREIGN.items()})
    log, skipped = bag_analysis.read_run_from_bag(tmp_path / "run")
    assert skipped == len(FOREIGN)
    _assert_the_simulators_run(log)
    _assert_the_simulators_run(run_log_from_bag(tmp_path / "run"))


def test_every_decision_is_rebuilt_from_the_changes_and_the_per_sample_signal():
    """Issue 25: /supervisor/decisions carries a joint's entry only when its decision changes, and
    /supervisor/settled each sample's decided joints and scores; the reader gives the engine's
    log, one decision per joint per sample, as the per-sample messages of old bags did."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from arm_interfaces import topics
    from arm_interfaces.messages import settled_msg, stamp

    def entries(k, *rows):
        m = DiagnosticArray()
        m.header.stamp = stamp(k * PERIOD_NS)
        m.status = [DiagnosticStatus(name=j, message=rule, hardware_id="rules", values=[
            KeyValue(key="sample", value=str(k)), KeyValue(key="variant", value=str(v)),
            KeyValue(key="score", value="nan"), KeyValue(key="in_force_from", value=str(k + 1)),
            KeyValue(key="request", value=request)]) for j, v, rule, request in rows]
        return (k, m)

    decisions = [entries(0, ("joint_1", 2, "rule 5", "none"), ("joint_2", 2, "rule 5", "none")),
                 entries(3, ("joint_1", 1, "rule 2", "set")), entries(4, ("joint_1", 1, "rule 2", "none"))]
    signal = {k: settled_msg(k * PERIOD_NS, ["joint_1", "joint_2"], [0.25 * k, -0.25 * k]) for k in range(6)}
    signal[2] = settled_msg(2 * PERIOD_NS, [], [])          # mode off at sample 2: nothing decided
    settled = [(k, m) for k, m in sorted(signal.items())] + [(5, signal[5])]   # sample 5 said twice
    got = bag_analysis.supervisor_decisions({topics.SUPERVISOR_DECISIONS: decisions,
                                             topics.SUPERVISOR_SETTLED: settled}, PERIOD_NS)
    expected = []
    for k in (0, 1, 3, 4, 5):
        v1, rule1 = (2, "rule 5") if k < 3 else (1, "rule 2")
        expected += [(k, "joint_1", v1, rule1, 0.25 * k), (k, "joint_2", 2, "rule 5", -0.25 * k)]
    assert got == expected
    # A bag from before the change (no signal): every entry is a sample's decision.
    old = bag_analysis.supervisor_decisions({topics.SUPERVISOR_DECISIONS: decisions}, PERIOD_NS)
    assert [d[:4] for d in old] == [(0, "joint_1", 2, "rule 5"), (0, "joint_2", 2, "rule 5"),
                                   (3, "joint_1", 1, "rule 2"), (4, "joint_1", 1, "rule 2")]
