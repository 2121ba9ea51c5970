"""Every message a node takes from the wire is checked before use (issue 19): the sample
assembler of the controllers and the supervisor counts and skips what the simulator would
never send, a forged message never replaces the real one of its sample, and the run's
reference (latched once) is refused unless it is one the simulator sends."""
from __future__ import annotations

import math

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces.assembly import SampleAssembler
from rclpy.serialization import serialize_message

from arm_interfaces.cdr import JointStateReader, read_float64_array
from arm_interfaces.messages import (MAX_TRAJECTORY_BYTES, RunReference, decode_observation, encode_sample,
                                     joint_state, trajectory_msg)
from arm_interfaces.signals import Observation, ReferencePoint, ReferenceTrajectory

NAMES = ("joint_1", "joint_2", "joint_3")
T_NS = 10_000_000


# As the nodes' assemblers read what they take raw.
READ_STATE = {"state": JointStateReader([(NAMES, 3, 3, 3)]).read}
READ_SAMPLE = {**READ_STATE, "values": read_float64_array}


def sample(k):
    """(the state, the per-sample reference and the values as the simulator sends them; the state
    and the values serialized)."""
    ref = ReferencePoint(np.array([0.1, 0.2, 0.3]), np.zeros(3), np.zeros(3))
    obs = Observation(k=k, t=k * 0.01, position=np.array([0.0, 0.8, 0.6]), velocity=np.zeros(3),
                      effort=np.zeros(3), reference=ref, reference_next=ref, power=True, load=False)
    js, tr, values, _ = encode_sample(NAMES, obs, T_NS)
    return js, tr, values


def state_msg(k):
    """Sample k's state as a JointState message, to forge from (serialized by rclpy to be sent)."""
    return joint_state(NAMES, k * T_NS, [0.0, 0.8, 0.6], [0.0] * 3, [0.0] * 3)


def trajectory(rows=4):
    ref = np.tile([0.1, 0.2, 0.3], (rows, 1))
    return trajectory_msg(NAMES, T_NS, ref, np.zeros_like(ref), np.zeros_like(ref))


def forged_trajectories():
    """(message, the reason it is refused for) of every way a reference can be no run's."""
    empty = JointTrajectory()
    empty.joint_names = list(NAMES)
    short, nan, late, foreign = trajectory(), trajectory(), trajectory(), trajectory()
    short.points[1].positions = [0.0]
    nan.points[2].accelerations = [0.0, -math.inf, 0.0]
    late.points[3].time_from_start.nanosec += 1
    foreign.joint_names = ["joint_3", "joint_2", "joint_1"]
    return [(empty, "no points"), (short, "point 1 with 1 positions"), (nan, "accelerations: not finite"),
            (late, "point 3 at 0 s 30000001 ns"), (foreign, "for joint_3, joint_2, joint_1")]


def test_forged_reference_trajectories_are_counted_and_refused_and_the_run_s_is_kept():
    """The latched /reference/trajectory: what is no reference for the run's joints and period is
    refused in one line; the first good one is the run's, and one that differs later is refused."""
    errors = []
    ref = RunReference(NAMES, T_NS, errors.append)
    for forged, why in forged_trajectories():
        assert not ref.take(serialize_message(forged))
        assert why in errors[-1], (why, errors[-1])
    assert ref.trajectory is None
    real = serialize_message(trajectory())
    assert ref.take(real) and not ref.take(real)    # a second delivery of the same: taken once, no refusal
    assert len(errors) == 5
    assert not ref.take(serialize_message(trajectory(rows=5)))
    assert "differs from the run's" in errors[-1]
    js = READ_STATE["state"](sample(3)[0])
    obs = decode_observation(js, ref.trajectory, None, 0.01, T_NS)
    assert obs.reference.position.tolist() == obs.reference_next.position.tolist() == [0.1, 0.2, 0.3]
    # Past the last point, the last (as the simulator's observation): sample 3 is the last row.
    last = decode_observation(READ_STATE["state"](sample(7)[0]), ref.trajectory, None, 0.01, T_NS)
    assert last.reference is ref.trajectory.points[3]


def test_an_oversized_reference_is_refused_before_it_is_parsed():
    errors = []
    assert not RunReference(NAMES, T_NS, errors.append).take(b"\x00\x01\x00\x00" + bytes(MAX_TRAJECTORY_BYTES))
    assert f"at most {MAX_TRAJECTORY_BYTES} expected" in errors[0]


def test_oversized_and_foreign_states_are_refused_by_size():
    errors = []
    a = SampleAssembler(("state",), T_NS, lambda k, slot: None, errors.append, joints=NAMES, readers=READ_STATE)
    js = state_msg(0)
    js.name = [f"j{i}" for i in range(10**5)]
    a.add("state", serialize_message(js))
    other = state_msg(0)
    other.name = ["joint_3", "joint_2", "joint_1"]
    a.add("state", serialize_message(other))
    assert a.refused == 2 and "100000 names" in errors[0] and "expected joint_1" in errors[1]


def test_a_flood_is_logged_five_times_then_counted():
    errors = []
    a = SampleAssembler(("state",), T_NS, lambda k, slot: None, errors.append, joints=NAMES, readers=READ_STATE)
    for k in range(100):
        forged = state_msg(k)
        forged.effort = [math.nan] * 3
        a.add("state", serialize_message(forged))
    assert a.refused == 100 and len(errors) == 5 and "only counted" in errors[-1]


def test_forged_sample_values_are_refused_with_one_counted_line_and_never_reach_the_supervisor():
    """/arm_status/values is header-less: the sample it belongs to is its first number, so a
    forged one must not be taken for a sample, nor replace the real one."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    done, errors = [], []
    a = SampleAssembler(("state", "values"), T_NS, lambda k, slot: done.append((k, slot)), errors.append,
                        joints=NAMES, readers=READ_SAMPLE)
    js, _, real = sample(4)
    laid_out = Float64MultiArray(data=[4.0, 1.0, 0.0])
    laid_out.layout.dim = [MultiArrayDimension(label="x", size=3, stride=3)]
    forged = [Float64MultiArray(data=[4.0, 1.0]), Float64MultiArray(data=[4.5, 1.0, 0.0]),
              Float64MultiArray(data=[-4.0, 1.0, 0.0]), Float64MultiArray(data=[math.nan, 1.0, 0.0]),
              Float64MultiArray(data=[4.0, 0.5, 0.0]), Float64MultiArray(data=[4.0, 1.0, math.inf]),
              Float64MultiArray(data=[2.0**40, 1.0, 0.0]), laid_out, Float64MultiArray(data=[0.0] * 10**5)]
    a.add("values", real)
    for m in forged:
        a.add("values", serialize_message(m))     # as they come off the wire: the supervisor reads them raw
    a.add("state", js)
    assert a.refused == len(forged) == 9 and len(errors) == 5
    assert "2 numbers" in errors[0] and "4.5" in errors[1] and "-4.0" in errors[2] and "nan" in errors[3]
    assert "power = 0.5" in errors[4]
    [(k, slot)] = done
    assert k == 4 and slot["values"] == read_float64_array(real)
    obs = decode_observation(slot["state"], ReferenceTrajectory(*(np.zeros((1, 3)),) * 3), slot["values"], 0.01, T_NS)
    assert (obs.power, obs.load) == (True, False)
