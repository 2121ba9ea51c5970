"""The sample assembler (arm_interfaces.assembly): one call per complete sample, whatever the arrival order."""
from __future__ import annotations

from itertools import permutations

import pytest
from sensor_msgs.msg import JointState

from arm_interfaces.assembly import SampleAssembler
from arm_interfaces.messages import stamp

PERIOD_NS = 10_000_000
PARTS = ("state", "reference", "status")


def msg(k: int, offset_ns: int = 0) -> JointState:
    m = JointState()
    m.header.stamp = stamp(k * PERIOD_NS + offset_ns)
    return m


def assembler():
    done, errors = [], []
    return SampleAssembler(PARTS, PERIOD_NS, lambda k, slot: done.append((k, dict(slot))), errors.append), done, errors


@pytest.mark.parametrize("order", list(permutations(PARTS)))
def test_a_sample_completes_once_when_its_last_part_arrives(order):
    a, done, errors = assembler()
    msgs = {p: msg(4) for p in PARTS}
    for i, part in enumerate(order):
        assert not done
        a.add(part, msgs[part])
    assert [k for k, _ in done] == [4] and errors == []
    assert all(done[0][1][p] is msgs[p] for p in PARTS)
    assert a.pending == {}


def test_interleaved_samples_complete_in_turn_and_older_incomplete_ones_are_dropped():
    a, done, _ = assembler()
    a.add("state", msg(1))             # sample 1 never completes
    a.add("state", msg(2))
    a.add("reference", msg(2))
    a.add("state", msg(3))
    a.add("status", msg(2))
    assert [k for k, _ in done] == [2]
    assert set(a.pending) == {3}, "sample 1 is dropped once 2 completes; 3 is still coming"
    a.add("reference", msg(3))
    a.add("status", msg(3))
    assert [k for k, _ in done] == [2, 3] and a.pending == {}


def test_a_message_off_the_sample_grid_is_reported_and_ignored():
    a, done, errors = assembler()
    a.add("state", msg(1, offset_ns=5))
    assert done == [] and a.pending == {}
    assert errors == ["state message ignored: stamp 10000005 ns is not a multiple of the control period 10000000 ns"]
