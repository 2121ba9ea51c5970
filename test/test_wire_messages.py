"""Every message a node takes from the wire is checked before use (issue 19): the sample
assembler of the controllers and the supervisor counts and skips what the simulator would
never send, and a forged message never replaces the real one of its sample."""
from __future__ import annotations

import math

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces.assembly import SampleAssembler
from arm_interfaces.messages import decode_observation, encode_sample
from arm_interfaces.signals import Observation, ReferencePoint

NAMES = ("joint_1", "joint_2", "joint_3")
T_NS = 10_000_000


def sample(k):
    ref = ReferencePoint(np.array([0.1, 0.2, 0.3]), np.zeros(3), np.zeros(3))
    obs = Observation(k=k, t=k * 0.01, position=np.array([0.0, 0.8, 0.6]), velocity=np.zeros(3),
                      effort=np.zeros(3), reference=ref, reference_next=ref, power=True, load=False)
    js, tr, values, _ = encode_sample(NAMES, obs, T_NS)
    return js, tr, values


def forged_references(k):
    empty = JointTrajectory()
    empty.header.stamp = sample(k)[1].header.stamp
    empty.joint_names = list(NAMES)
    short = sample(k)[1]
    short.points[1].positions = [0.0]
    nan = sample(k)[1]
    nan.points[0].positions = [math.nan, 0.0, 0.0]
    return [empty, short, nan]


def test_forged_references_are_counted_and_skipped_and_the_real_one_is_used():
    done, errors = [], []
    a = SampleAssembler(("state", "reference", "values"), T_NS, lambda k, slot: done.append((k, slot)),
                        errors.append, joints=NAMES)
    js, tr, st = sample(3)
    a.add("reference", tr)
    for forged in forged_references(3):   # after the real one: it must not be replaced
        a.add("reference", forged)
    a.add("state", js)
    a.add("values", st)
    assert a.refused == 3 and len(errors) == 3
    assert "0 points" in errors[0] and "1 positions" in errors[1] and "not finite" in errors[2]
    [(k, slot)] = done
    assert k == 3 and slot["reference"] is tr
    obs = decode_observation(slot["state"], slot["reference"], slot["values"], 0.01, T_NS)
    assert obs.reference.position.tolist() == [0.1, 0.2, 0.3]


def test_oversized_and_foreign_states_are_refused_by_size():
    errors = []
    a = SampleAssembler(("state",), T_NS, lambda k, slot: None, errors.append, joints=NAMES)
    js = sample(0)[0]
    js.name = [f"j{i}" for i in range(10**5)]
    a.add("state", js)
    other = sample(0)[0]
    other.name = ["joint_3", "joint_2", "joint_1"]
    a.add("state", other)
    assert a.refused == 2 and "100000 names" in errors[0] and "expected joint_1" in errors[1]


def test_a_flood_is_logged_five_times_then_counted():
    errors = []
    a = SampleAssembler(("reference",), T_NS, lambda k, slot: None, errors.append, joints=NAMES)
    for k in range(100):
        a.add("reference", forged_references(k)[0])
    assert a.refused == 100 and len(errors) == 5 and "only counted" in errors[-1]


def test_forged_sample_values_are_refused_with_one_counted_line_and_never_reach_the_supervisor():
    """/arm_status/values is header-less: the sample it belongs to is its first number, so a
    forged one must not be taken for a sample, nor replace the real one."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    done, errors = [], []
    a = SampleAssembler(("state", "values"), T_NS, lambda k, slot: done.append((k, slot)), errors.append,
                        joints=NAMES)
    js, _, real = sample(4)
    laid_out = Float64MultiArray(data=[4.0, 1.0, 0.0])
    laid_out.layout.dim = [MultiArrayDimension(label="x", size=3, stride=3)]
    forged = [Float64MultiArray(data=[4.0, 1.0]), Float64MultiArray(data=[4.5, 1.0, 0.0]),
              Float64MultiArray(data=[-4.0, 1.0, 0.0]), Float64MultiArray(data=[math.nan, 1.0, 0.0]),
              Float64MultiArray(data=[4.0, 0.5, 0.0]), Float64MultiArray(data=[4.0, 1.0, math.inf]),
              Float64MultiArray(data=[2.0**40, 1.0, 0.0]), laid_out, Float64MultiArray(data=[0.0] * 10**5)]
    a.add("values", real)
    for m in forged:
        a.add("values", m)
    a.add("state", js)
    assert a.refused == len(forged) == 9 and len(errors) == 5
    assert "2 numbers" in errors[0] and "4.5" in errors[1] and "-4.0" in errors[2] and "nan" in errors[3]
    assert "power = 0.5" in errors[4]
    [(k, slot)] = done
    assert k == 4 and slot["values"] is real
    obs = decode_observation(slot["state"], sample(4)[1], slot["values"], 0.01, T_NS)
    assert (obs.power, obs.load) == (True, False)
