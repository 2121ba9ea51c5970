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


@pytest.mark.parametrize("k, power, load", [(0, True, False), (7, False, True), (123456, True, True)])
def test_an_observation_crosses_the_wire_bit_for_bit(k, power, load):
    obs = observation(k, power, load)
    state, ref, status, clock = encode_sample(NAMES, obs, PERIOD_NS, {"saturations": 2})
    back = decode_observation(state, ref, status, PERIOD, PERIOD_NS)
    assert (back.k, back.t, back.power, back.load) == (k, k * PERIOD, power, load)
    for a, b in [(obs.position, back.position), (obs.velocity, back.velocity), (obs.effort, back.effort),
                 (obs.reference.position, back.reference.position),
                 (obs.reference_next.acceleration, back.reference_next.acceleration)]:
        assert a.tobytes() == b.tobytes()
    assert list(state.name) == list(NAMES) and clock.clock == state.header.stamp
    assert status_values(status)["saturations"] == "2"


def test_status_values_keep_floats_exact_and_their_order():
    msg = status_msg(0, "x", "warn", "running", {"b": 0.1 + 0.2, "a": 3, "c": "text"})
    assert status_values(msg) == {"b": repr(0.1 + 0.2), "a": "3", "c": "text"}
    assert list(status_values(msg)) == ["b", "a", "c"]


def test_a_stamp_off_the_sample_grid_is_refused():
    assert sample_of(stamp(30_000_000), PERIOD_NS) == 3
    with pytest.raises(ValueError, match="not a multiple of the control period"):
        sample_of(stamp(30_000_001), PERIOD_NS)
