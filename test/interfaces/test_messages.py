"""The wire translation (arm_interfaces.messages): encode_sample / decode_observation, status values, stamps."""
from __future__ import annotations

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
    from rclpy.serialization import serialize_message

    from arm_interfaces.messages import read_trajectory, trajectory_msg

    obs = observation(k, power, load)
    state, ref, values, clock = encode_sample(NAMES, obs, PERIOD_NS)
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
    for point, sent in zip(ref.points, (obs.reference, obs.reference_next)):
        assert np.array(point.positions).tobytes() == sent.position.tobytes()
        assert np.array(point.accelerations).tobytes() == sent.acceleration.tobytes()
    assert list(state.name) == list(NAMES) and clock.clock == state.header.stamp
    assert list(values.data) == [k, power, load] and not values.layout.dim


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
