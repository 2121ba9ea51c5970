"""The JointState codec the nodes read and write the state and the commands with (arm_interfaces.cdr):
the same message as rclpy's own serialization, both ways, to the bit; what is no JointState refused in one line."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from arm_interfaces.cdr import JointStateData, JointStateReader, JointStateWriter, read_joint_state

NAMES = ("joint_1", "joint_2", "joint_3")
# Values whose bits a decimal round trip or a float32 would change: the sign of zero, subnormals, infinities, NaN.
ODD = [np.nextafter(1.0, 2.0), -0.0, 5e-324, 1e300, math.inf, -math.inf, 1 / 3]


def message(names, t_ns, position, velocity, effort, frame_id=""):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
    msg.header.frame_id = frame_id
    msg.name, msg.position, msg.velocity, msg.effort = list(names), list(position), list(velocity), list(effort)
    return msg


def bits(values) -> bytes:
    return struct.pack(f"<{len(values)}d", *values)


def cases():
    rng = np.random.default_rng(3)
    out = [(NAMES, 0, rng.standard_normal(3), rng.standard_normal(3), rng.standard_normal(3)),
           (NAMES, 2**31 * 10**9 - 1, ODD[:3], ODD[3:6], ODD[4:7]),
           (("joint_2",), 10_000_000, [], [], [ODD[1]]),
           (NAMES, 7 * 10**9 + 5, [], [], ODD[:3]),
           (("ä", "joint_long_name_of_seventeen"), 1, [1.0, 2.0], [3.0], [])]
    return [(n, t, [float(x) for x in p], [float(x) for x in v], [float(x) for x in e]) for n, t, p, v, e in out]


@pytest.mark.parametrize("case", cases())
def test_what_rclpy_serializes_is_read_to_the_bit(case):
    names, t_ns, p, v, e = case
    for frame_id in ("", "base_link"):
        data = serialize_message(message(names, t_ns, p, v, e, frame_id))
        got = read_joint_state(data)
        assert (got.stamp_ns, got.name) == (t_ns, tuple(names))
        assert (bits(got.position), bits(got.velocity), bits(got.effort)) == (bits(p), bits(v), bits(e))
        # The reader's fast path gives the same, whether or not the bytes are laid out as its writer's.
        reader = JointStateReader([(names, len(p), len(v), len(e))])
        assert reader.read(data) == got


@pytest.mark.parametrize("case", cases())
def test_what_the_writer_writes_is_the_message_rclpy_reads_and_the_reader_s_fast_path_reads(case):
    names, t_ns, p, v, e = case
    writer = JointStateWriter(names, len(p), len(v), len(e))
    data = writer.write(t_ns, *[a for a in (p, v, e) if a])
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, tuple(msg.name), msg.header.frame_id) == \
        (t_ns, tuple(names), "")
    assert (bits(msg.position), bits(msg.velocity), bits(msg.effort)) == (bits(p), bits(v), bits(e))
    assert len(data) == writer.size
    reader = JointStateReader([(names, len(p), len(v), len(e))])
    fast, slow = reader.read(data), read_joint_state(data)
    assert isinstance(fast, JointStateData)
    assert fast.stamp_ns == slow.stamp_ns == t_ns and fast.name == slow.name == tuple(names)
    assert [bits(a) for a in fast[2:]] == [bits(a) for a in slow[2:]] == [bits(p), bits(v), bits(e)]


def test_nan_keeps_its_bits_through_the_writer_and_the_reader():
    nan = struct.unpack("<d", struct.pack("<Q", 0x7FF8_0000_0000_0BAD))[0]
    data = JointStateWriter(NAMES, 0, 0, 3).write(0, [nan, 0.0, 1.0])
    assert bits(JointStateReader([(NAMES, 0, 0, 3)]).read(data).effort) == bits([nan, 0.0, 1.0])


def test_one_reader_takes_each_of_several_layouts_of_the_same_size_by_its_names():
    """The simulator's reader: one command per joint, all of the same size, told apart by the name."""
    reader = JointStateReader([((n,), 0, 0, 1) for n in NAMES] + [(NAMES, 0, 0, 3)])
    for i, n in enumerate(NAMES):
        got = reader.read(JointStateWriter((n,), 0, 0, 1).write(20_000_000, [float(i)]))
        assert got == JointStateData(20_000_000, (n,), (), (), (float(i),))
    other = reader.read(JointStateWriter(("joint_9",), 0, 0, 1).write(0, [1.0]))
    assert other.name == ("joint_9",)        # not one it expects: read all the same, for the node to refuse


def forged():
    good = JointStateWriter(NAMES, 3, 3, 3).write(10**9, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    big = bytearray(good)
    struct.pack_into("<I", big, 4 + 8 + 8, 10**9)        # the names' count, after stamp and empty frame id
    no_nul = bytearray(good)
    no_nul[4 + 8 + 8 + 4 + 4 + 7] = ord("x")             # the NUL after "joint_1"
    late_ns = bytearray(good)
    struct.pack_into("<I", late_ns, 8, 10**9)
    latin = bytearray(good)
    latin[4 + 8 + 8 + 4 + 4] = 0xFF
    xcdr2 = b"\x00\x07" + good[2:]
    return [(b"", "does not start with a plain CDR"), (b"\x00\x01\x00\x00\x01", "no room for its stamp"),
            (xcdr2, "does not start with a plain CDR"), (bytes(big), "1000000000 names: more than the"),
            (bytes(no_nul), "without its terminating NUL"), (bytes(late_ns), "1000000000 ns past the second"),
            (bytes(latin), "not UTF-8"), (good[:-9], "3 efforts: more than the 19 bytes left"), (good[:-4], "truncated in its efforts"),
            (good[:22], "truncated at its names"), (good[:30], "3 names: more than the"),
            (bytes(160), "frame id without its terminating NUL")]   # big-endian CDR, an empty string


@pytest.mark.parametrize("data, why", forged())
def test_what_is_no_joint_state_is_refused_in_one_line(data, why):
    for read in (read_joint_state, JointStateReader([(NAMES, 3, 3, 3)]).read):
        with pytest.raises(ValueError, match=why):
            read(data)


def test_a_count_is_compared_with_the_bytes_before_anything_is_read():
    data = b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 1) + b"\x00\x00\x00\x00" + struct.pack("<I", 2**32 - 1)
    with pytest.raises(ValueError, match="4294967295 names: more than the"):
        read_joint_state(data)


def float64_array(data, dims=(), data_offset=0):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray(data=list(data))
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride) for label, size, stride in dims]
    msg.layout.data_offset = data_offset
    return msg


ARRAYS = [([], (), 0), ([7.0, 1.0, 0.0], (), 0), (ODD, (), 0), ([1.0] * 11, (("x", 11, 11),), 0),
          ([0.5, 2.5], (("rows", 1, 2), ("colümns", 2, 2)), 3)]


@pytest.mark.parametrize("data, dims, data_offset", ARRAYS)
def test_a_float64_array_rclpy_serializes_is_read_to_the_bit_and_the_writer_s_is_the_one_rclpy_reads(
        data, dims, data_offset):
    from std_msgs.msg import Float64MultiArray

    from arm_interfaces.cdr import ArrayLayout, Float64ArrayWriter, read_float64_array

    got = read_float64_array(serialize_message(float64_array(data, dims, data_offset)))
    assert got.layout == ArrayLayout(tuple(dims), data_offset) and bits(got.data) == bits(data)
    if not dims and not data_offset:
        written = Float64ArrayWriter(len(data)).write(data)
        back = deserialize_message(written, Float64MultiArray)
        assert bits(back.data) == bits(data) and not back.layout.dim and back.layout.data_offset == 0
        assert read_float64_array(written) == got


def forged_arrays():
    from arm_interfaces.cdr import Float64ArrayWriter

    good = Float64ArrayWriter(3).write([1.0, 2.0, 3.0])
    many = bytearray(good)
    struct.pack_into("<I", many, 12, 2**31)                  # the numbers' count
    dims = bytearray(good)
    struct.pack_into("<I", dims, 4, 5)                       # five dimensions in 32 bytes
    return [(good[:3], "truncated at its dimensions"), (good[:-1], "truncated in its numbers"),
            (good[:-5], "3 numbers: more than the 23 bytes left"), (b"\x01" + good[1:], "does not start with a plain CDR"),
            (bytes(many), "2147483648 numbers: more than the"), (bytes(dims), "5 dimensions: more than the"),
            (b"\x00\x07" + good[2:], "does not start with a plain CDR"), (good[:10], "truncated at its data offset")]


@pytest.mark.parametrize("data, why", forged_arrays())
def test_what_is_no_float64_array_is_refused_in_one_line(data, why):
    from arm_interfaces.cdr import read_float64_array

    with pytest.raises(ValueError, match=why):
        read_float64_array(data)


@pytest.mark.parametrize("joints, scores", [(NAMES, [math.nan, 0.25, -1.0]), (("joint_2",), [0.5]), ((), [])])
def test_the_supervisor_s_serialized_signal_is_its_message(joints, scores):
    """SettledEncoder: what the supervisor sends every sample, the same JointState as settled_msg."""
    from arm_interfaces.messages import SettledEncoder, settled_msg, settled_sample

    encoder = SettledEncoder()
    for k in (0, 7, 2**31 - 1):
        data = encoder.encode(k * 10_000_000, joints, scores)
        back, want = deserialize_message(data, JointState), settled_msg(k * 10_000_000, joints, scores)
        assert (back.header.stamp, list(back.name), bits(back.position)) == \
            (want.header.stamp, list(want.name), bits(want.position))
        assert settled_sample(data, 10_000_000) == k


@pytest.mark.parametrize("points", [2, 1, 3])
def test_the_reference_writer_writes_the_joint_trajectory_rclpy_reads(points):
    """/reference as the simulator sends it (ReferenceWriter): every stamp, name, number and
    time_from_start as written. (rclpy's own serialization of the same message is the same bytes
    but for its padding, which it leaves uninitialised, and 4 to 20 bytes after the message, the
    surplus of its size estimate, also uninitialised.)"""
    from trajectory_msgs.msg import JointTrajectory

    from arm_interfaces.cdr import ReferenceWriter

    period_ns = 10_000_000
    rows = [[ODD[(3 * i + j) % len(ODD)] for j in range(3)] for i in range(3 * points)]
    t_ns = 2**31 * 10**9 - 1
    data = ReferenceWriter(NAMES, points, period_ns).write(t_ns, *rows)
    msg = deserialize_message(data, JointTrajectory)
    assert (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, msg.header.frame_id) == (t_ns, "")
    assert tuple(msg.joint_names) == NAMES and len(msg.points) == points
    for i, pt in enumerate(msg.points):
        assert [bits(pt.positions), bits(pt.velocities), bits(pt.accelerations)] == [bits(r) for r in rows[3 * i:3 * i + 3]]
        assert len(pt.effort) == 0
        assert pt.time_from_start.sec * 10**9 + pt.time_from_start.nanosec == i * period_ns


def test_the_clock_writer_writes_the_clock_rclpy_writes():
    from rosgraph_msgs.msg import Clock

    from arm_interfaces.cdr import write_clock

    for t_ns in (0, 10_000_000, 12_345_678_901, 2**31 * 10**9 - 1):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 10**9)
        assert write_clock(t_ns) == serialize_message(msg)     # no padding: equal to the byte
