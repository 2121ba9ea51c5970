"""The wire translation (arm_interfaces.messages): encode_sample / decode_observation, status values, stamps."""
from __future__ import annotations

import re

import numpy as np
import pytest

from arm_interfaces.messages import (decode_observation, encode_sample, sample_of, stamp, status_msg,
                                     status_values)
from arm_interfaces.signals import Observation, ReferencePoint

PERIOD, PERIOD_NS = 0.01, 10_000_000
NAMES = ("joint_1", "joint_2", "joint_3")


def observation(k: int, power=True, load=False) -> Observation:
    rng = np.random.default_rng(k)
    ref = lambda: ReferencePoint(*(rng.standard_normal(3) for _ in range(3)))  # noqa: E731
    return Observation(k=k, t=k * PERIOD, position=rng.standard_normal(3) * 1e-7, velocity=rng.standard_normal(3),
                       effort=np.array([np.nextafter(1.0, 2.0), -0.0, 1e300]), reference=ref(),
                       reference_next=ref(), power=power, load=load)


@pytest.mark.parametrize("k, power, load", [(0, True, False), (7, False, True), (1234, True, True)])
def test_an_observation_crosses_the_wire_bit_for_bit(k, power, load):
    """The state, the numbers and the per-sample /reference as the simulator sends them, and the
    reference as the nodes take it (the whole trajectory, latched, through its serialized form):
    the rebuilt observation is the one sent, to the bit."""
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import JointTrajectory

    from arm_interfaces.cdr import JointStateReader, read_float64_array
    from arm_interfaces.messages import read_trajectory, trajectory_msg

    obs = observation(k, power, load)
    sent, ref, sent_values, clock = encode_sample(NAMES, obs, PERIOD_NS)
    state = JointStateReader([(NAMES, 3, 3, 3)]).read(sent)    # as the nodes take them
    values = read_float64_array(sent_values)
    rows = np.random.default_rng(k + 1).standard_normal((3, k + 3, 3))   # k, k+1 and one more
    for i, point in ((k, obs.reference), (k + 1, obs.reference_next)):
        rows[:, i] = point.position, point.velocity, point.acceleration
    trajectory = read_trajectory(serialize_message(trajectory_msg(NAMES, PERIOD_NS, *rows)), NAMES, PERIOD_NS)
    back = decode_observation(state, trajectory, values, PERIOD, PERIOD_NS)
    assert (back.k, back.t, back.power, back.load) == (k, k * PERIOD, power, load)
    for a, b in [(obs.position, back.position), (obs.velocity, back.velocity), (obs.effort, back.effort),
                 (obs.reference.position, back.reference.position),
                 (obs.reference.velocity, back.reference.velocity),
                 (obs.reference_next.acceleration, back.reference_next.acceleration)]:
        assert a.tobytes() == b.tobytes()
    ref, clock = deserialize_message(ref, JointTrajectory), deserialize_message(clock, Clock)   # as any tool takes them
    assert tuple(ref.joint_names) == NAMES
    assert ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec == k * PERIOD_NS
    for i, (point, sent) in enumerate(zip(ref.points, (obs.reference, obs.reference_next))):
        assert np.array(point.positions).tobytes() == sent.position.tobytes()
        assert np.array(point.velocities).tobytes() == sent.velocity.tobytes()
        assert np.array(point.accelerations).tobytes() == sent.acceleration.tobytes()
        assert point.time_from_start.sec * 10**9 + point.time_from_start.nanosec == i * PERIOD_NS
    assert state.name == NAMES and clock.clock.sec * 10**9 + clock.clock.nanosec == state.stamp_ns == k * PERIOD_NS
    assert list(values.data) == [k, power, load] and not values.layout.dim
    # The supervisor's observation when no unit it runs reads the state: from the numbers alone.
    from arm_interfaces.messages import decode_observation_without_state
    from arm_interfaces.signals import without_state

    bare, want = decode_observation_without_state(k, trajectory, values, PERIOD), without_state(back)
    assert (bare.k, bare.t, bare.power, bare.load) == (want.k, want.t, want.power, want.load)
    assert bare.position is bare.velocity is bare.effort is None
    assert bare.reference_next.acceleration.tobytes() == obs.reference_next.acceleration.tobytes()
    assert bare.reference.position.tobytes() == obs.reference.position.tobytes()


def test_status_values_keep_floats_exact_and_their_order():
    msg = status_msg(0, "x", "warn", "running", {"b": 0.1 + 0.2, "a": 3, "c": "text"})
    assert status_values(msg) == {"b": repr(0.1 + 0.2), "a": "3", "c": "text"}
    assert list(status_values(msg)) == ["b", "a", "c"]


def test_a_stamp_off_the_sample_grid_is_refused():
    assert sample_of(stamp(30_000_000), PERIOD_NS) == 3
    with pytest.raises(ValueError, match="not a multiple of the control period"):
        sample_of(stamp(30_000_001), PERIOD_NS)


def test_the_run_description_carries_the_final_sample_and_the_values_layout():
    import json

    from arm_interfaces.messages import read_run_description, run_description

    msg = run_description(360, PERIOD_NS, NAMES, "composite")
    d = read_run_description(msg, PERIOD_NS)
    assert d["final_sample"] == 360 and d["status_heartbeat_samples"] == 100
    assert [f["name"] for f in d["values"]["fields"]] == ["sample", "power", "load"]
    assert d["values"]["topic"] == "/arm_status/values"
    with pytest.raises(ValueError, match="control period of 10000000 ns"):
        read_run_description(msg, 2 * PERIOD_NS)
    for forged, says in (("[1, 2]", "not a JSON object"), ("{", "not JSON"), ("x" * 70000, "at most"),
                         (json.dumps({**d, "final_sample": -1}), "final_sample = -1"),
                         (json.dumps({**d, "final_sample": 1.5}), "final_sample = 1.5"),
                         (json.dumps({**d, "values": {"fields": [{"name": "power"}]}}), "fields"),
                         (json.dumps({**d, "values": {"fields": 3}}), "fields"), (json.dumps({**d, "values": 1}), "fields"),
                         ("[" * 60000, "not JSON")):
        with pytest.raises(ValueError, match=says):
            read_run_description(type(msg)(data=forged))


def _mrac_layout():
    from arm_interfaces.diagnostics import MracDiagnostics
    from arm_interfaces.messages import StatusLayout

    return StatusLayout.of("joint_2_controller", "mrac2", ["joint_2"], MracDiagnostics)


def test_a_controllers_values_and_their_latched_layout_cross_the_wire():
    """/<node>/status/values: [k, the command per joint, the record's numbers], read back by the layout
    the controller latches (name, unit and kind of each number); a centralized law's commands per joint."""
    import math
    import struct

    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray, String

    from arm_interfaces.diagnostics import MracDiagnostics, NoDiagnostics
    from arm_interfaces.messages import StatusLayout, read_status_layout, status_values_msg

    layout = _mrac_layout()
    assert layout.names == ("sample", "command.joint_2", *MracDiagnostics.names())
    assert layout.fields[:3] == (("sample", "1", "int"), ("command.joint_2", "u", "float"), ("variant", "1", "int"))
    wire = deserialize_message(serialize_message(layout.message()), String)
    assert read_status_layout(wire) == layout
    d = MracDiagnostics(variant=3, a1=math.nan, b0=-0.0, prediction_error=math.inf, command=1 / 3, held=True)
    msg = deserialize_message(serialize_message(status_values_msg(41, [1 / 3], d.to_numbers())), Float64MultiArray)
    k, typed = layout.check(msg)
    assert k == 41 and typed[0] == 3 and typed[-2:] == [True, False]
    back = MracDiagnostics.from_numbers(layout.record_numbers(msg.data))
    assert [struct.pack("<d", x) for x in back.to_numbers()] == [struct.pack("<d", x) for x in d.to_numbers()]
    central = StatusLayout.of("arm_controller", "computed_torque", NAMES, NoDiagnostics)
    assert central.names == ("sample", "command.joint_1", "command.joint_2", "command.joint_3")
    assert central.check(status_values_msg(0, [1.0, 2.0, 3.0], [])) == (0, [])


def test_controller_values_from_the_wire_that_are_not_the_layouts_are_refused():
    """Every refusal in one line: wrong length (compared first), a layout of their own, a sample that is
    not an index, a non-finite command, a record number not of its kind."""
    import math

    from std_msgs.msg import MultiArrayDimension

    from arm_interfaces.diagnostics import MracDiagnostics
    from arm_interfaces.messages import status_values_msg

    layout = _mrac_layout()
    good = status_values_msg(5, [0.5], MracDiagnostics(variant=2).to_numbers())

    def forged(**change):
        data = list(good.data)
        for i, v in change.get("at", {}).items():
            data[i] = v
        msg = type(good)(data=change.get("data", data))
        if change.get("dim"):
            msg.layout.dim = [MultiArrayDimension(label="x", size=1, stride=1)]
        return msg

    cases = {
        "controller values with 10 numbers; 11 (sample, 1 command(s), MracDiagnostics) expected": forged(data=good.data[:-1]),
        "controller values with 3 numbers": forged(data=[5.0, 1.0, 0.0]),
        "a layout of their own": forged(dim=True),
        "sample 5.5: not a sample index": forged(at={0: 5.5}),
        "sample -1.0: not a sample index": forged(at={0: -1.0}),
        "sample nan: not a sample index": forged(at={0: math.nan}),
        "controller values command: not finite": forged(at={1: math.inf}),
        "MracDiagnostics.variant = 2.5; an integer expected": forged(at={2: 2.5}),
        "MracDiagnostics.held = 3.0; 0 or 1 expected": forged(at={9: 3.0}),
    }
    for message, msg in cases.items():
        with pytest.raises(ValueError, match=re.escape(message)) as e:
            layout.check(msg)
        assert "\n" not in str(e.value)
    # Unchecked record part: left to from_numbers, which refuses it the same way.
    assert layout.check(forged(at={2: 2.5}), typed=False)[0] == 5
    with pytest.raises(ValueError, match="variant = 2.5"):
        MracDiagnostics.from_numbers(layout.record_numbers(forged(at={2: 2.5}).data))


@pytest.mark.parametrize("text, why", [
    ("[]", "not a JSON object"), ("{", "not JSON"), ("[" * 100000 + "]" * 100000, "characters"),
    ('{"node": 1, "controller": "x", "record": "y"}', "node = 1, a string expected"),
    ('{"node": "n", "controller": "x", "record": "y", "joints": [], "fields": []}', "joints is not a list"),
    ('{"node": "n", "controller": "x", "record": "y", "joints": ["joint_1"], "fields": [{"name": "sample"}]}',
     "fields is not a list"),
    ('{"node": "n", "controller": "x", "record": "y", "joints": ["joint_1"], "fields": '
     '[{"name": "sample", "unit": "1", "kind": "int"}, {"name": "variant", "unit": "1", "kind": "int"}]}',
     "sample, command.joint_1 first"),
    ('{"node": "n", "controller": "x", "record": "y", "joints": ["joint_1"], "fields": '
     '[{"name": "sample", "unit": "1", "kind": "int"}, {"name": "command.joint_1", "unit": "u", "kind": "float"},'
     ' {"name": "a", "unit": "1", "kind": "float"}, {"name": "a", "unit": "1", "kind": "int"}]}', "each name once"),
])
def test_a_forged_status_layout_is_refused_in_one_line(text, why):
    from std_msgs.msg import String

    from arm_interfaces.messages import read_status_layout

    with pytest.raises(ValueError, match=re.escape(why)) as e:
        read_status_layout(String(data=text))
    assert "\n" not in str(e.value)
