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


def _memory_bag(form: str, variants: list[int]) -> dict:
    """A read bag (topic -> [(log time, message)]) of len(variants) + 1 samples where joint_1's MRAC
    controller reports ``variants``: as numbers by its layout (``new``, since 2026-12-21: with its
    status text on change, a forged values message and a re-send) or as the per-sample status text
    the controllers sent before (``old``)."""
    from sensor_msgs.msg import JointState

    from arm_interfaces import topics
    from arm_interfaces.diagnostics import MracDiagnostics
    from arm_interfaces.messages import StatusLayout, joint_state, status_msg, status_values_msg

    steps = len(variants)
    node = topics.controller_node_name("joint_1")
    out = {topics.JOINT_STATES: [(k, joint_state(NAMES, k * PERIOD_NS, [0.0] * 3, [0.0] * 3, [0.0] * 3))
                                 for k in range(steps + 1)]}
    assert isinstance(out[topics.JOINT_STATES][0][1], JointState)
    records = [MracDiagnostics(variant=v, a1=0.5, command=0.25) for v in variants]
    if form == "old":
        text = [status_msg(k * PERIOD_NS, node, "ok", "running",
                           {**{n: repr(float(x)) if f == "float" else str(int(x)) if f != "bool" else str(bool(x))
                               for n, f, x in zip(r.names(), r.kinds(), r.to_numbers())}, "command": 0.25})
                for k, r in enumerate(records)]
        out[topics.controller_status_topic(node)] = list(enumerate(text))
        return out
    layout = StatusLayout.of(node, "mrac2", ["joint_1"], MracDiagnostics)
    values = [status_values_msg(k, [0.25], r.to_numbers()) for k, r in enumerate(records)]
    resent = status_values_msg(2, [0.25], MracDiagnostics(variant=3).to_numbers())   # not the first of sample 2
    forged = status_values_msg(1, [0.25], [3.0])                                     # not the layout's
    out[topics.controller_layout_topic(node)] = [(0, layout.message())]
    out[topics.controller_values_topic(node)] = [(k, m) for k, m in enumerate(values)] + [(9, resent), (9, forged)]
    out[topics.controller_status_topic(node)] = [(0, status_msg(0, node, "ok", "running", {"variant": 1}))]
    return out


def test_the_variants_read_the_same_from_a_controllers_numbers_and_from_an_old_bags_text():
    """A bag recorded since 2026-12-21 holds each controller's record as numbers by its latched
    layout; an older one as the per-sample status text. Both give the same variant per sample
    (the last sample, not stepped, carries the one before), and the status text on change, now
    sent only when the variant changes, is not read as a sample's report."""
    variants = [2, 2, 1, 1, 3]
    old = bag_analysis.read_run_from_bag("old", 0.01, bag=_memory_bag("old", variants))[0]
    new = bag_analysis.read_run_from_bag("new", 0.01, bag=_memory_bag("new", variants))[0]
    expected = variants + [variants[-1]]
    assert old.variant[:, 0].tolist() == new.variant[:, 0].tolist() == expected
    assert (old.variant[:, 1:] == 0).all() and (new.variant[:, 1:] == 0).all()   # joints with no controller


def test_a_controllers_numbers_without_a_layout_that_reads_give_no_variants_and_a_warning():
    from std_msgs.msg import String

    from arm_interfaces import topics

    bag = _memory_bag("new", [2, 1, 1])
    node = topics.controller_node_name("joint_1")
    bag[topics.controller_layout_topic(node)] = [(0, String(data="{not json"))]
    log = bag_analysis.read_run_from_bag("foreign", 0.01, bag=bag)[0]
    # The numbers cannot be read without their layout, and the text on change is no per-sample report.
    assert (log.variant == 0).all()
    assert bag_analysis.controller_layouts(bag) == {} and bag_analysis.old_status_nodes(bag) == []
    from arm_graph.bag_report import completeness_warnings
    assert any("no layout that reads" in w for w in completeness_warnings(bag, log))
