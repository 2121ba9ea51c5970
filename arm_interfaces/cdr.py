"""The graph's per-sample messages in their serialized form (CDR), read and written without rosidl's Python messages.

The lockstep graph's per-sample state (``/joint_states``) and commands
(``/joint_commands``) are ``sensor_msgs/JointState``; its per-sample numbers
(``/arm_status/values``, each controller's ``/<node>/status/values``) are
``std_msgs/Float64MultiArray``. rclpy turns a taken message into Python objects
field by field (a ``JointState``, its ``Header``, a ``Time``, a list of names,
three ``array('d')``) and a published one back, and those conversions were the
largest share of a node's Python per sample after the transport's own work
(docs/performance.md, "Issue 25's fourth round"). The nodes therefore take
these topics raw (``create_subscription(..., raw=True)``) and read them with
:class:`JointStateReader` and :func:`read_float64_array`, and publish the bytes
:class:`JointStateWriter` and :class:`Float64ArrayWriter` fill; the simulator
writes its per-sample ``/reference`` (:class:`ReferenceWriter`) and ``/clock``
(:func:`write_clock`) so too. The wire is
unchanged: the bytes are the messages any ROS tool reads, and what any ROS tool
sends is read (any frame id, any layout, either endianness).

Layouts (plain CDR, XCDR1, as Fast DDS writes it): a 4-byte encapsulation header,
then, aligned relative to the end of that header. A JointState: ``int32 sec``,
``uint32 nanosec``, ``string frame_id`` (uint32 length with the NUL, the
bytes), ``sequence<string> name``, and ``sequence<float64>`` position, velocity,
effort (uint32 count, padding to 8, the doubles). A Float64MultiArray:
``sequence<MultiArrayDimension> dim`` (label, size, stride), ``uint32
data_offset``, ``sequence<float64> data``.
"""
from __future__ import annotations

import struct
from operator import itemgetter
from typing import NamedTuple

# The encapsulations a serialized message may start with: plain CDR and XCDR2, little or big endian.
_ENCAPSULATIONS = {b"\x00\x01": "<", b"\x00\x07": "<", b"\x00\x00": ">", b"\x00\x06": ">"}
# Plain CDR only: what rmw_fastrtps writes (XCDR2, which it does not use for ROS types, lays
# sequences of strings out differently, and is refused by the readers of whole messages).
_ENDIAN = {b"\x00\x01": "<", b"\x00\x00": ">"}
_CDR_LE = b"\x00\x01\x00\x00"


def read_stamp_ns(data, what: str) -> int:
    """The header stamp (ns) a serialized stamped message starts with: its first member, laid out
    alike in every encapsulation of :data:`_ENCAPSULATIONS`. ValueError in one line (naming the
    message ``what``) unless ``data`` starts with one, then a stamp below one second's nanoseconds."""
    endian = _ENCAPSULATIONS.get(bytes(data[:2]))
    if endian is None or len(data) < 12:
        raise ValueError(f"{what} of {len(data)} bytes that does not start with a CDR header and a stamp")
    sec, nanosec = struct.unpack_from(endian + "iI", data, 4)
    if nanosec >= 1_000_000_000:
        raise ValueError(f"{what} stamped with {nanosec} ns past the second")
    return sec * 1_000_000_000 + nanosec


class JointStateData(NamedTuple):
    """A JointState as the nodes read it from the wire: the header stamp in nanoseconds, the names,
    and the three float64 arrays as tuples (the frame id is read, and not kept: no node uses it)."""

    stamp_ns: int
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


class _Reader:
    """Plain CDR read in order from a memoryview, every length checked against the bytes left."""

    def __init__(self, view, endian: str, what: str):
        self.view, self.endian, self.what, self.pos, self.size = view, endian, what, 4, len(view)

    def _align(self, to: int) -> None:
        self.pos += -(self.pos - 4) % to

    def _numbers(self, code: str, width: int, n: int, where: str) -> tuple:
        """``n`` numbers of ``width`` bytes (``struct`` ``code``), aligned to their width; ValueError
        ("truncated ``where``") if the bytes end first."""
        self._align(width)
        if self.pos + width * n > self.size:
            raise ValueError(f"{self.what} truncated {where}")
        out = struct.unpack_from(f"{self.endian}{n}{code}", self.view, self.pos)
        self.pos += width * n
        return out

    def u32s(self, n: int, what: str) -> tuple:
        return self._numbers("I", 4, n, f"at its {what}")

    def count(self, what: str, each: int) -> int:
        (n,) = self.u32s(1, what)
        if n * each > self.size - self.pos:
            raise ValueError(f"{self.what} with {n} {what}: more than the {self.size - self.pos} bytes left of its "
                             f"{self.size} hold")
        return n

    def string(self, what: str) -> str:
        n = self.count(what, 1)
        if n == 0 or self.view[self.pos + n - 1] != 0:
            raise ValueError(f"{self.what} {what} without its terminating NUL")
        try:
            text = str(self.view[self.pos:self.pos + n - 1], "utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{self.what} {what} that is not UTF-8") from None
        self.pos += n
        return text

    def doubles(self, what: str) -> tuple:
        n = self.count(what, 8)
        if not n:
            return ()
        return self._numbers("d", 8, n, f"in its {what}")


def read_joint_state(data) -> JointStateData:
    """The JointState serialized in ``data`` (bytes as a raw subscription hands them); ValueError
    in one line unless it is one: a known encapsulation, every length within the bytes, each
    string NUL-terminated UTF-8, nanoseconds below one second."""
    view = memoryview(data)
    size = len(view)
    endian = _ENDIAN.get(bytes(view[:2]))
    if endian is None:
        raise ValueError(f"joint state of {size} bytes that does not start with a plain CDR encapsulation")
    if size < 12:
        raise ValueError(f"joint state of {size} bytes: no room for its stamp")
    stamp = read_stamp_ns(view, "joint state")
    reader = _Reader(view, endian, "joint state")
    reader.pos = 12
    reader.string("frame id")
    names = tuple(reader.string("name") for _ in range(reader.count("names", 5)))
    arrays = [reader.doubles(what) for what in ("positions", "velocities", "efforts")]
    return JointStateData(stamp, names, *arrays)


class _Layout:
    """A serialized message laid out once: a stamp first, then constant bytes (counts, strings,
    padding, fixed numbers) with zeros where each run of doubles goes, which
    :class:`_StampedWriter` turns into one ``struct`` format. Every padding byte is zero."""

    def __init__(self):
        self.out = bytearray(_CDR_LE)
        self.doubles = []                # (offset, count) of each non-empty array
        self.out.extend(bytes(8))        # the stamp: the first member of every message laid out here

    def pad(self, to: int) -> None:
        self.out.extend(bytes(-(len(self.out) - len(_CDR_LE)) % to))

    def u32(self, n: int) -> None:
        self.pad(4)
        self.out.extend(struct.pack("<I", n))

    def time(self, t_ns: int) -> None:
        """A constant builtin_interfaces Time or Duration (int32 sec, uint32 nanosec)."""
        self.pad(4)
        self.out.extend(struct.pack("<iI", *divmod(t_ns, 1_000_000_000)))

    def string(self, text: str) -> None:
        b = str(text).encode("utf-8") + b"\x00"
        self.u32(len(b))
        self.out.extend(b)

    def frame_and_names(self, names) -> None:
        """After the stamp: the header's frame id (empty, as every node's message) and a
        sequence<string> of joint ``names`` (a JointState's ``name``, a JointTrajectory's
        ``joint_names``)."""
        self.string("")
        names = list(names)
        self.u32(len(names))
        for n in names:
            self.string(n)

    def array(self, n: int) -> None:
        """A sequence<float64> of ``n`` doubles, filled per message (none: just its count)."""
        self.u32(n)
        if n:
            self.pad(8)
            self.doubles.append((len(self.out), n))
            self.out.extend(bytes(8 * n))


class _StampedWriter:
    """Messages of one :class:`_Layout`, each one ``struct.pack`` of the constant bytes, the stamp
    and the doubles. :meth:`write` returns ``bytes``: what ``Publisher.publish`` sends raw."""

    def __init__(self, layout: _Layout):
        out, base = layout.out, len(_CDR_LE)
        # The format: the encapsulation, the stamp, then each run of constant bytes as an "s" field
        # holding them and each array as its doubles. The unpacked tuple's indices of each constant
        # run (constant_at) and each array (arrays): what JointStateReader reads back.
        fmt, self._constants, at = ["<4siI"], [], base + 8
        self.constant_at, self.arrays, i = [], [], 3
        for off, n in layout.doubles + [(len(out), 0)]:
            if off > at:
                fmt.append(f"{off - at}s")
                self._constants.append(bytes(out[at:off]))
                self.constant_at.append(i)
                i += 1
            if n:
                fmt.append(f"{n}d")
                self.arrays.append(slice(i, i + n))
                i += n
            at = off + 8 * n
        self._struct = struct.Struct("".join(fmt))
        self._head = bytes(out[:base])
        self.size = len(out)

    def write(self, t_ns: int, *arrays) -> bytes:
        """The message stamped ``t_ns`` with the given arrays: one per non-empty array, in the
        layout's order, each of its declared length (struct.error otherwise)."""
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        args = [self._head, sec, nanosec]
        constants = iter(self._constants)
        # Between the stamp and each array, and after the last, a run of constant bytes.
        args.append(next(constants))
        for a in arrays:
            args.extend(a)
            c = next(constants, None)
            if c is not None:
                args.append(c)
        return self._struct.pack(*args)


class JointStateWriter(_StampedWriter):
    """Serialized JointStates of fixed names (``names``) and array lengths, filled per sample.

    Everything but the stamp and the doubles is the same every sample, so it is laid out once, and a
    message is one ``struct.pack`` of the constant bytes, the stamp and the doubles in their places.
    ``position``/``velocity``/``effort``: how many values each array holds (0 for an empty one, as a
    command's position and velocity). The frame id is empty, as the nodes' messages were."""

    def __init__(self, names, position: int, velocity: int, effort: int):
        layout = _Layout()
        layout.frame_and_names(names)
        self.counts = (position, velocity, effort)
        for n in self.counts:
            layout.array(n)
        super().__init__(layout)
        nonempty = iter(self.arrays)
        self.slices = tuple(next(nonempty) if c else slice(0, 0) for c in self.counts)


class ReferenceWriter(_StampedWriter):
    """The simulator's per-sample ``/reference`` serialized (``trajectory_msgs/JointTrajectory``):
    the joints ``names``, and ``points`` points ``period_ns`` apart, each with a position, a
    velocity and an acceleration per joint and no effort; empty frame id. :meth:`write` takes the
    points' arrays in order (point 0's positions, velocities, accelerations, then point 1's...)."""

    def __init__(self, names, points: int, period_ns: int):
        names = list(names)
        layout = _Layout()
        layout.frame_and_names(names)
        layout.u32(points)
        for i in range(points):
            for _ in range(3):
                layout.array(len(names))
            layout.array(0)              # effort
            layout.time(i * period_ns)   # time_from_start
        super().__init__(layout)


_CLOCK = struct.Struct("<4siI")


def write_clock(t_ns: int) -> bytes:
    """A serialized ``rosgraph_msgs/Clock`` of ``t_ns``: its one member is a builtin Time."""
    return _CLOCK.pack(_CDR_LE, *divmod(t_ns, 1_000_000_000))


class JointStateReader:
    """:func:`read_joint_state` with a fast path for the layouts a node expects.

    ``layouts``: (names, position, velocity, effort) of each JointState the node expects, as a
    :class:`JointStateWriter` of the same arguments writes it. A message of one of these sizes is
    unpacked with that writer's format in one call, and taken if every constant run (counts, names,
    zero padding) is the expected one; anything else (another publisher's padding, another frame
    id, other names) is read by :func:`read_joint_state`. Either way the result is the same."""

    def __init__(self, layouts):
        self._by_size: dict[int, list] = {}
        for layout in layouts:
            w = JointStateWriter(*layout)
            # itemgetter of several indices gives a tuple, of one the item: compared as it gives them.
            constants = tuple(w._constants) if len(w.constant_at) > 1 else w._constants[0]
            self._by_size.setdefault(w.size, []).append(
                (w._struct, w._head, constants, itemgetter(*w.constant_at), *w.slices, tuple(layout[0])))

    def read(self, data) -> JointStateData:
        for fmt, head, constants, constant_of, p, v, e, names in self._by_size.get(len(data), ()):
            u = fmt.unpack(data)
            if u[0] == head and constant_of(u) == constants and u[2] < 1_000_000_000:
                return JointStateData(u[1] * 1_000_000_000 + u[2], names, u[p], u[v], u[e])
        return read_joint_state(data)


class ArrayLayout(NamedTuple):
    """A Float64MultiArray's ``layout`` as read: ``dim`` ((label, size, stride), ...) and ``data_offset``."""

    dim: tuple
    data_offset: int


class Float64ArrayData(NamedTuple):
    """A ``std_msgs/Float64MultiArray`` as the nodes read it: ``layout`` and ``data`` (a tuple), under
    the message's own field names, so that what checks a message checks this alike."""

    layout: ArrayLayout
    data: tuple


_NO_LAYOUT = ArrayLayout((), 0)
_HEAD = struct.Struct("<4sIII")   # the encapsulation; no dims, data_offset, the count (then 4 bytes of padding)


def read_float64_array(data) -> Float64ArrayData:
    """The Float64MultiArray serialized in ``data``; ValueError in one line unless it is one (as
    :func:`read_joint_state` checks a JointState). A message without a layout of its own, little
    endian (what every node writes: :class:`Float64ArrayWriter`), is unpacked in two calls."""
    size = len(data)
    if size >= 20 and data[:4] == _CDR_LE:
        _, dims, offset, n = _HEAD.unpack_from(data)
        if dims == 0 and offset == 0 and size == 20 + 8 * n:
            return Float64ArrayData(_NO_LAYOUT, struct.unpack_from(f"<{n}d", data, 20))
    view = memoryview(data)
    endian = _ENDIAN.get(bytes(view[:2]))
    if endian is None:
        raise ValueError(f"float64 array of {size} bytes that does not start with a plain CDR encapsulation")
    reader = _Reader(view, endian, "float64 array")
    dims = tuple((reader.string("dimension label"), *reader.u32s(2, "dimension size and stride"))
                 for _ in range(reader.count("dimensions", 12)))
    (offset,) = reader.u32s(1, "data offset")
    return Float64ArrayData(ArrayLayout(dims, offset), reader.doubles("numbers"))


class Float64ArrayWriter:
    """Serialized Float64MultiArrays of ``n`` numbers and no layout of their own (as the graph sends
    its per-sample numbers: their layout is latched apart), one ``struct.pack`` each."""

    def __init__(self, n: int):
        self.n = n
        self._struct = struct.Struct(f"<4sIII4x{n}d")

    def write(self, numbers) -> bytes:
        return self._struct.pack(_CDR_LE, 0, 0, self.n, *numbers)
