"""``sensor_msgs/JointState`` in its serialized form (CDR), read and written without rosidl's Python messages.

The lockstep graph's per-sample state (``/joint_states``) and commands
(``/joint_commands``) are JointStates. rclpy turns a taken message into Python
objects field by field (a ``JointState``, its ``Header``, a ``Time``, a list of
names, three ``array('d')``) and a published one back, and those conversions
were the largest share of a node's Python per sample after the transport's own
work (docs/performance.md, "Issue 25's fourth round"). The nodes therefore
take these topics raw (``create_subscription(..., raw=True)``) and read them
with :func:`read_joint_state`, and publish the bytes :class:`JointStateWriter`
fills. The wire is unchanged: the bytes are the JointState any ROS tool reads,
and a JointState any ROS tool sends is read (any frame id, either endianness).

Layout (plain CDR, XCDR1, as Fast DDS writes it): a 4-byte encapsulation header,
then, aligned relative to the end of that header: ``int32 sec``, ``uint32
nanosec``, ``string frame_id`` (uint32 length with the NUL, the bytes),
``sequence<string> name``, and ``sequence<float64>`` position, velocity, effort
(uint32 count, padding to 8, the doubles).
"""
from __future__ import annotations

import struct
from operator import itemgetter
from typing import NamedTuple

# Plain CDR, little and big endian: what rmw_fastrtps writes (XCDR2, which it does not use for ROS
# types, lays sequences of strings out differently and is refused).
_ENDIAN = {b"\x00\x01": "<", b"\x00\x00": ">"}
_CDR_LE = b"\x00\x01\x00\x00"


class JointStateData(NamedTuple):
    """A JointState as the nodes read it from the wire: the header stamp in nanoseconds, the names,
    and the three float64 arrays as tuples (the frame id is read, and not kept: no node uses it)."""

    stamp_ns: int
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


def read_joint_state(data) -> JointStateData:
    """The JointState serialized in ``data`` (bytes as a raw subscription hands them); ValueError
    in one line unless it is one: a known encapsulation, every length within the bytes, each
    string NUL-terminated UTF-8, nanoseconds below one second."""
    view = memoryview(data)
    size = len(view)
    endian = _ENDIAN.get(bytes(view[:2]))
    if endian is None:
        raise ValueError(f"joint state of {size} bytes that does not start with a plain CDR encapsulation")
    u32 = struct.Struct(endian + "I")
    base = 4
    pos = base

    def count(what: str, each: int) -> int:
        nonlocal pos
        pos += -(pos - base) % 4
        if pos + 4 > size:
            raise ValueError(f"joint state truncated at its {what}")
        (n,) = u32.unpack_from(view, pos)
        pos += 4
        if n * each > size - pos:
            raise ValueError(f"joint state with {n} {what}: more than the {size - pos} bytes left of its {size} hold")
        return n

    def string(what: str) -> str:
        nonlocal pos
        n = count(what, 1)
        if n == 0 or view[pos + n - 1] != 0:
            raise ValueError(f"joint state {what} without its terminating NUL")
        try:
            text = str(view[pos:pos + n - 1], "utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"joint state {what} that is not UTF-8") from None
        pos += n
        return text

    if size < base + 8:
        raise ValueError(f"joint state of {size} bytes: no room for its stamp")
    sec, nanosec = struct.unpack_from(endian + "iI", view, pos)
    pos += 8
    if nanosec >= 1_000_000_000:
        raise ValueError(f"joint state stamped with {nanosec} ns past the second")
    string("frame id")
    names = tuple(string("name") for _ in range(count("names", 5)))
    arrays = []
    for what in ("positions", "velocities", "efforts"):
        n = count(what, 8)
        if n:
            pos += -(pos - base) % 8
            if pos + 8 * n > size:
                raise ValueError(f"joint state truncated in its {what}")
            arrays.append(struct.unpack_from(f"{endian}{n}d", view, pos))
            pos += 8 * n
        else:
            arrays.append(())
    return JointStateData(sec * 1_000_000_000 + nanosec, names, *arrays)


class JointStateWriter:
    """Serialized JointStates of fixed names (``names``) and array lengths, filled per sample.

    Everything but the stamp and the doubles is the same every sample, so it is laid out once, and a
    message is one ``struct.pack`` of the constant bytes, the stamp and the doubles in their places.
    ``position``/``velocity``/``effort``: how many values each array holds (0 for an empty one, as a
    command's position and velocity). The frame id is empty, as the nodes' messages were, and every
    padding byte is zero. :meth:`write` returns ``bytes``: what ``Publisher.publish`` sends raw."""

    def __init__(self, names, position: int, velocity: int, effort: int):
        out = bytearray(_CDR_LE)
        base = len(out)
        doubles = []                     # (offset, count) of each non-empty array

        def pad(to: int) -> None:
            out.extend(bytes(-(len(out) - base) % to))

        def u32(n: int) -> None:
            pad(4)
            out.extend(struct.pack("<I", n))

        def string(text: str) -> None:
            b = text.encode("utf-8") + b"\x00"
            u32(len(b))
            out.extend(b)

        out.extend(bytes(8))             # the stamp
        string("")                       # frame_id
        names = [str(n) for n in names]
        u32(len(names))
        for n in names:
            string(n)
        self.counts = (position, velocity, effort)
        for n in self.counts:
            u32(n)
            if n:
                pad(8)
                doubles.append((len(out), n))
                out.extend(bytes(8 * n))
        # The format: the encapsulation, the stamp, then each run of constant bytes (counts, names,
        # padding) as an "s" field holding them and each array as its doubles.
        fmt, self._constants, at = ["<4siI"], [], base + 8
        for off, n in doubles + [(len(out), 0)]:
            if off > at:
                fmt.append(f"{off - at}s")
                self._constants.append(bytes(out[at:off]))
            if n:
                fmt.append(f"{n}d")
            at = off + 8 * n
        self._struct = struct.Struct("".join(fmt))
        self._head = bytes(out[:base])
        self.size = len(out)

    def write(self, t_ns: int, *arrays) -> bytes:
        """The message stamped ``t_ns`` with the given arrays: one per non-empty array, in the
        order position, velocity, effort, each of its declared length (struct.error otherwise)."""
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
            fields = w._struct.format[1:]
            # The unpacked tuple: head, sec, nanosec, then constant runs and doubles in format order.
            constant_at, arrays, i = [], [], 3
            for code in _codes(fields)[3:]:
                if code.endswith("s"):
                    constant_at.append(i)
                    i += 1
                else:
                    n = int(code[:-1])
                    arrays.append(slice(i, i + n))
                    i += n
            nonempty = iter(arrays)
            slices = tuple(next(nonempty) if c else None for c in w.counts)
            # itemgetter of several indices gives a tuple, of one the item: compared as it gives them.
            constants = tuple(w._constants) if len(constant_at) > 1 else w._constants[0]
            self._by_size.setdefault(w.size, []).append(
                (w._struct, w._head, constants, itemgetter(*constant_at), slices, tuple(layout[0])))

    def read(self, data) -> JointStateData:
        for fmt, head, constants, constant_of, slices, names in self._by_size.get(len(data), ()):
            v = fmt.unpack(data)
            if v[0] == head and constant_of(v) == constants and v[2] < 1_000_000_000:
                return JointStateData(v[1] * 1_000_000_000 + v[2], names,
                                      *(v[s] if s is not None else () for s in slices))
        return read_joint_state(data)


def _codes(fmt: str) -> list[str]:
    """The fields of a struct format of counted codes ("4s", "i", "3d") one by one."""
    out, num = [], ""
    for ch in fmt:
        if ch.isdigit():
            num += ch
        else:
            out.append(num + ch)
            num = ""
    return out
