"""Translation between the core's arrays and the graph's messages, both ways.

The simulator encodes sample k with :func:`encode_sample`, a controller node
decodes it with :func:`decode_observation` (the supervisor with the sample's
``/arm_status/values`` too: power and load); keeping both directions in one
module is what makes the rebuilt :class:`Observation` bit-identical to the one
the in-process engine hands its controllers (float64 all the way).
"""
from __future__ import annotations

import json
import math
from array import array
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from arm_interfaces.cdr import (Float64ArrayData, Float64ArrayWriter, JointStateData, JointStateWriter, ReferenceWriter,
                                read_stamp_ns, write_clock)
from arm_interfaces.diagnostics import typed_numbers
from arm_interfaces.records import positional
from arm_interfaces.signals import Observation, ReferenceTrajectory
from arm_interfaces.topics import ARM_VALUES, ARM_VALUES_FIELDS, STATUS_HEARTBEAT_S, controller_values_topic

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR}
# The most numbers a controller's status layout may name (a law reports about a dozen): a bound
# on the work a message from the wire can cause.
MAX_STATUS_VALUES = 256
# The run description is a few hundred bytes; a bound on what a forged one costs to parse.
MAX_RUN_DESCRIPTION = 65536
VALUES_FIELDS = tuple(name for name, _, _ in ARM_VALUES_FIELDS)
# A run's whole reference is one latched message, about 112 bytes a point of three joints: the
# longest run (an hour at 100 Hz) is 40 MB. A bound on what a forged one costs to read.
MAX_TRAJECTORY_BYTES = 64 * 2**20
# Sample indices are carried as float64: exact up to 2^53, far beyond any run (2^31 samples).
MAX_SAMPLE = 2**31 - 1


def stamp(t_ns: int) -> Time:
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def sample_of(t: Time, period_ns: int) -> int:
    """The sample index k of a stamp t_k = k T; ValueError if it is not on the grid."""
    return grid_sample(stamp_ns(t), period_ns)


def grid_sample(ns: int, period_ns: int) -> int:
    """The sample index k of a time ``ns`` = k T in nanoseconds; ValueError if it is not on the grid."""
    k, rest = divmod(ns, period_ns)
    if rest:
        raise ValueError(f"stamp {ns} ns is not a multiple of the control period {period_ns} ns")
    return k


def joint_state(names, t_ns: int, position, velocity, effort) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(names)
    msg.position = [float(x) for x in position]
    msg.velocity = [float(x) for x in velocity]
    msg.effort = [float(x) for x in effort]
    return msg


def _duration(ns: int) -> Duration:
    return Duration(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def status_msg(t_ns: int, name: str, level: str, message: str, values: dict) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp(t_ns)
    st = DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id="stanford_arm")
    st.values = [KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v)) for k, v in values.items()]
    msg.status = [st]
    return msg


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}


def values_of(msg: Float64MultiArray) -> dict[str, float]:
    """A checked /arm_status/values message as ``{field: value}``."""
    return dict(zip(VALUES_FIELDS, msg.data))


def heartbeat_samples(period: float) -> int:
    """Samples between two heartbeats of the status text: STATUS_HEARTBEAT_S of simulated time."""
    return max(1, int(round(STATUS_HEARTBEAT_S / period)))


# The kinds a number of a controller's values may be (arm_interfaces.diagnostics.Diagnostics.kinds).
VALUE_KINDS = ("float", "int", "count", "bool")
VALUES_TYPE = "std_msgs/msg/Float64MultiArray"


@dataclass(frozen=True)
class StatusLayout:
    """The layout of a controller's ``/<node>/status/values``: ``fields`` holds (name, unit, kind)
    of each number in order: ``sample`` (the sample index k: the message has no header), then
    ``command.<joint>`` (the effort sent for k, one per joint of the controller, unit ``u``), then
    the fields of the law's diagnostics record ``record`` in declaration order
    (:meth:`arm_interfaces.diagnostics.Diagnostics.layout`). The controller latches it once, before
    its first sample, on ``/<node>/status/layout`` (:meth:`message`)."""

    node: str
    controller: str
    joints: tuple[str, ...]
    record: str
    fields: tuple[tuple[str, str, str], ...]

    @classmethod
    def of(cls, node: str, controller: str, joints, record_type) -> "StatusLayout":
        joints = tuple(joints)
        return cls(node, controller, joints, record_type.__name__,
                   (("sample", "1", "int"), *((f"command.{j}", "u", "float") for j in joints),
                    *((n, u, kind) for (n, u), kind in zip(record_type.layout(), record_type.kinds()))))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f[0] for f in self.fields)

    def record_numbers(self, data):
        """The record's part of a checked values message (after the sample and the commands)."""
        return data[1 + len(self.joints):]

    def message(self) -> String:
        return String(data=json.dumps({
            "node": self.node, "controller": self.controller, "joints": list(self.joints), "record": self.record,
            "topic": controller_values_topic(self.node), "type": VALUES_TYPE,
            "fields": [{"name": n, "unit": u, "kind": k} for n, u, k in self.fields]}))

    def check(self, msg: Float64ArrayData | Float64MultiArray, typed: bool = True) -> tuple[int, list]:
        """(k, the record's numbers as their kinds' Python values) of a values message from the
        wire; ValueError in one line unless it is one of this layout: exactly its numbers (the
        length compared before anything is read), no layout of its own, an integral sample
        index, a finite command per joint, and each record number of its kind (``typed``
        False: the record's part is left to the caller, who rebuilds the record with
        :meth:`~arm_interfaces.diagnostics.Diagnostics.from_numbers`, which checks it)."""
        data = msg.data
        if len(data) != len(self.fields):
            raise ValueError(f"controller values with {len(data)} numbers; {len(self.fields)} "
                             f"(sample, {len(self.joints)} command(s), {self.record}) expected")
        if msg.layout.dim or msg.layout.data_offset:
            raise ValueError(f"controller values with a layout of their own; {self.node}'s latched one expected")
        k = data[0]
        if not (0 <= k <= MAX_SAMPLE) or k != int(k):
            raise ValueError(f"controller values for sample {k!r}: not a sample index")
        n = 1 + len(self.joints)
        _finite(data[1:n], "controller values command")
        if not typed:
            return int(k), []
        rest = self.fields[n:]
        return int(k), typed_numbers(self.record, [f[0] for f in rest], [f[2] for f in rest], data[n:])


def controller_numbers(k: int, effort, numbers) -> list[float]:
    """A controller's numbers of sample k on ``/<node>/status/values`` (:class:`StatusLayout`):
    the sample index, the effort sent (float64 each), the record's numbers
    (:meth:`~arm_interfaces.diagnostics.Diagnostics.to_numbers`)."""
    return [float(k), *effort, *numbers]


def status_values_msg(k: int, effort, numbers) -> Float64MultiArray:
    """:func:`controller_numbers` as a message, with no layout of its own (the nodes send them
    serialized: :class:`~arm_interfaces.cdr.Float64ArrayWriter`)."""
    return Float64MultiArray(data=controller_numbers(k, effort, numbers))


def _json_object(text: str, what: str) -> dict:
    """The JSON object a latched description holds; ValueError in one line if it is longer than
    :data:`MAX_RUN_DESCRIPTION` (compared before it is parsed) or no JSON object."""
    if len(text) > MAX_RUN_DESCRIPTION:
        raise ValueError(f"{what} of {len(text)} characters; at most {MAX_RUN_DESCRIPTION} expected")
    try:
        d = json.loads(text)
    except (ValueError, RecursionError):
        raise ValueError(f"{what} is not JSON") from None
    if not isinstance(d, dict):
        raise ValueError(f"{what} is not a JSON object")
    return d


def read_status_layout(msg: String) -> StatusLayout:
    """The layout in ``msg`` (a controller's ``/<node>/status/layout``), checked: ValueError in one
    line unless it is one as :meth:`StatusLayout.message` writes it (bounded in size and in
    numbers, names unique, ``sample`` then one ``command.<joint>`` per joint first)."""
    d = _json_object(msg.data, "status layout")
    for key in ("node", "controller", "record"):
        if not isinstance(d.get(key), str):
            raise ValueError(f"status layout: {key} = {d.get(key)!r}, a string expected")
    joints, fields = d.get("joints"), d.get("fields")
    if not (isinstance(joints, list) and 0 < len(joints) <= 64 and all(isinstance(j, str) for j in joints)):
        raise ValueError("status layout: joints is not a list of 1 to 64 names")
    if not (isinstance(fields, list) and len(fields) <= MAX_STATUS_VALUES
            and all(isinstance(f, dict) and isinstance(f.get("name"), str) and isinstance(f.get("unit"), str)
                    and f.get("kind") in VALUE_KINDS for f in fields)):
        raise ValueError(f"status layout: fields is not a list of at most {MAX_STATUS_VALUES} "
                         f"{{name, unit, kind in {', '.join(VALUE_KINDS)}}}")
    layout = StatusLayout(d["node"], d["controller"], tuple(joints), d["record"],
                          tuple((f["name"], f["unit"], f["kind"]) for f in fields))
    head = ("sample", *(f"command.{j}" for j in joints))
    if layout.names[:len(head)] != head or len(set(layout.names)) != len(layout.names):
        raise ValueError(f"status layout: fields {', '.join(layout.names[:len(head) + 1])}...; "
                         f"{', '.join(head)} first, and each name once, expected")
    return layout


def run_description(final_sample: int, period_ns: int, joints, scenario: str) -> String:
    """The latched /arm_run message, sent once before sample 0: which sample ends the run (the
    controllers do not answer it), the period, the joints, and the layout of /arm_status/values."""
    return String(data=json.dumps({
        "scenario": scenario, "final_sample": int(final_sample), "control_period_ns": int(period_ns),
        "joints": list(joints), "status_heartbeat_samples": heartbeat_samples(period_ns / 1e9),
        "values": {"topic": ARM_VALUES, "type": "std_msgs/msg/Float64MultiArray",
                   "fields": [{"name": n, "unit": u, "meaning": m} for n, u, m in ARM_VALUES_FIELDS]}}))


def read_run_description(msg: String, period_ns: int | None = None) -> dict:
    """The run description in ``msg``, checked (ValueError, one line, if it is not one as the
    simulator sends it, or is for another control period than ``period_ns``)."""
    d = _json_object(msg.data, "run description")
    for key, low, high in (("final_sample", 0, MAX_SAMPLE), ("control_period_ns", 1, 3600 * 10**9)):
        v = d.get(key)
        if type(v) is not int or not low <= v <= high:
            raise ValueError(f"run description: {key} = {v!r}, an integer in {low}..{high} expected")
    values = d.get("values")
    fields = values.get("fields") if isinstance(values, dict) else None
    if isinstance(fields, list):
        fields = [f.get("name") if isinstance(f, dict) else f for f in fields]
    if fields != list(VALUES_FIELDS):
        raise ValueError(f"run description: /arm_status/values fields {fields!r}; {list(VALUES_FIELDS)} expected")
    if period_ns is not None and d["control_period_ns"] != period_ns:
        raise ValueError(f"run description for a control period of {d['control_period_ns']} ns; this node's is "
                         f"{period_ns} ns")
    return d


class SampleEncoder:
    """The simulator's four messages of a sample, laid out once and written serialized every sample
    (:mod:`arm_interfaces.cdr`): rclpy's ``publish`` sends ``bytes`` as they are. Filling a rosidl
    message and serializing it cost far more: for the 2-point JointTrajectory and the Clock
    together, 23-27 us against 3 us in a loop, and 290 us against 60-65 with the caches cold, as a
    running graph finds them (docs/performance.md, issue 25's fifth round). The status text
    (:func:`status_msg`) goes out on change only.
    """

    def __init__(self, names, period_ns: int):
        self.period_ns = period_ns
        n = len(names)
        self.state = JointStateWriter(names, n, n, n)
        # (3.1) and (3.15) look one sample ahead: the points of k and k+1, T apart.
        self.reference = ReferenceWriter(names, 2, period_ns)
        self.values = Float64ArrayWriter(len(VALUES_FIELDS))

    def encode(self, obs: Observation):
        """The serialized (JointState, JointTrajectory, Float64MultiArray, Clock) of sample ``obs.k``.
        Each is also written alone (:meth:`state_of` ...): a node writes only what it will publish."""
        return self.state_of(obs), self.reference_of(obs), self.values_of(obs), self.clock_of(obs)

    def state_of(self, obs: Observation) -> bytes:
        return self.state.write(obs.k * self.period_ns, obs.position.tolist(), obs.velocity.tolist(),
                                obs.effort.tolist())

    def reference_of(self, obs: Observation) -> bytes:
        r, s = obs.reference, obs.reference_next
        return self.reference.write(obs.k * self.period_ns, r.position.tolist(), r.velocity.tolist(),
                                    r.acceleration.tolist(), s.position.tolist(), s.velocity.tolist(),
                                    s.acceleration.tolist())

    def values_of(self, obs: Observation) -> bytes:
        return self.values.write((float(obs.k), 1.0 if obs.power else 0.0, 1.0 if obs.load else 0.0))

    def clock_of(self, obs: Observation) -> bytes:
        return write_clock(obs.k * self.period_ns)


def encode_sample(names, obs: Observation, period_ns: int):
    """Sample k's serialized (JointState, JointTrajectory, Float64MultiArray, Clock): what
    :class:`SampleEncoder` writes."""
    return SampleEncoder(names, period_ns).encode(obs)


class CommandEncoder:
    """A controller's ``/joint_commands`` message, serialized (see :class:`SampleEncoder`): the
    joints' names and efforts, stamped t_k, no position or velocity."""

    def __init__(self, names):
        self.writer = JointStateWriter(names, 0, 0, len(names))

    def encode(self, t_ns: int, effort) -> bytes:
        return self.writer.write(t_ns, [float(u) for u in effort])


def check_values(data) -> int:
    """The sample index of /arm_status/values numbers ``data`` (a message's, or one read from a
    bag); ValueError unless they are exactly the layout's fields, an integral sample index, and
    power and load each 0 or 1. The length is compared before anything is read."""
    if len(data) != len(VALUES_FIELDS):
        raise ValueError(f"sample values with {len(data)} numbers; {len(VALUES_FIELDS)} "
                         f"({', '.join(VALUES_FIELDS)}) expected")
    k = data[0]
    if not (0 <= k <= MAX_SAMPLE) or k != int(k):
        raise ValueError(f"sample values for sample {k!r}: not a sample index")
    flags = data[1:]
    if any(v not in (0.0, 1.0) for v in flags):
        raise ValueError(f"sample values {', '.join(f'{n} = {v!r}' for n, v in zip(VALUES_FIELDS[1:], flags))}; "
                         "0 or 1 expected")
    return int(k)


def sample_index(msg, period_ns: int) -> int:
    """The sample a message belongs to: a state's stamp (:class:`~arm_interfaces.cdr.JointStateData`,
    as the nodes read it), or for /arm_status/values (header-less) its first number
    (:func:`check_values`); ValueError if it names none."""
    if isinstance(msg, (Float64ArrayData, Float64MultiArray)):
        return check_values(msg.data)
    if isinstance(msg, JointStateData):
        return grid_sample(msg.stamp_ns, period_ns)
    return sample_of(msg.header.stamp, period_ns)


def _finite(values, what: str) -> None:
    # A few float64 elements per field: math.isfinite on each costs a tenth of numpy's array round trip.
    if not all(map(math.isfinite, values)):
        raise ValueError(f"{what}: not finite")


def check_sample_message(msg, joints) -> None:
    """ValueError unless ``msg`` is one of a sample's messages as the simulator and the
    controllers publish them for ``joints`` (their names): a state with exactly these names
    and one finite position, velocity and effort each; sample values (/arm_status/values) of exactly the
    fields of the layout, with no layout of their own, an integral sample index, and power
    and load each 0 or 1. Every size is compared before anything is read, so a
    forged message costs what its header costs."""
    n = len(joints)
    if isinstance(msg, (JointStateData, JointState)):
        sizes = (len(msg.name), len(msg.position), len(msg.velocity), len(msg.effort))
        if sizes != (n,) * 4:
            raise ValueError(f"joint state with {sizes[0]} names, {sizes[1]} positions, {sizes[2]} velocities "
                             f"and {sizes[3]} efforts; {n} joints expected")
        if tuple(msg.name) != tuple(joints):
            raise ValueError(f"joint state for {', '.join(msg.name)}; expected {', '.join(joints)}")
        for what in ("position", "velocity", "effort"):
            _finite(getattr(msg, what), f"joint state {what}")
    elif isinstance(msg, (Float64ArrayData, Float64MultiArray)):
        check_values(msg.data)
        if msg.layout.dim or msg.layout.data_offset:
            raise ValueError("sample values with a layout of their own; the run description's expected")
    else:
        raise ValueError(f"unexpected message type {type(msg).__name__}")


def trajectory_msg(names, period_ns: int, position, velocity, acceleration) -> JointTrajectory:
    """The run's whole reference (``/reference/trajectory``, latched before sample 0): point k is
    row k of each array, at ``time_from_start`` k T from the run's start (stamp 0)."""
    msg = JointTrajectory()
    msg.joint_names = list(names)
    points = []
    for k, (p, v, a) in enumerate(zip(np.asarray(position, dtype=float).tolist(),
                                      np.asarray(velocity, dtype=float).tolist(),
                                      np.asarray(acceleration, dtype=float).tolist())):
        pt = JointTrajectoryPoint()
        pt.positions, pt.velocities, pt.accelerations = array("d", p), array("d", v), array("d", a)
        pt.time_from_start = _duration(k * period_ns)
        points.append(pt)
    msg.points = points
    return msg


def read_trajectory(data: bytes, joints, period_ns: int) -> ReferenceTrajectory:
    """The reference a node follows, from the serialized ``/reference/trajectory`` ``data``;
    ValueError (one line) unless it is one as the simulator sends it: at most
    :data:`MAX_TRAJECTORY_BYTES` (compared before it is parsed), for exactly ``joints``, at
    least one point, each with one finite position, velocity and acceleration per joint,
    point k at k T."""
    from rclpy.serialization import deserialize_message

    if len(data) > MAX_TRAJECTORY_BYTES:
        raise ValueError(f"reference trajectory of {len(data)} bytes; at most {MAX_TRAJECTORY_BYTES} expected")
    try:
        msg = deserialize_message(data, JointTrajectory)
    except Exception as exc:   # rclpy raises its own RCLError for bytes that are no JointTrajectory
        raise ValueError(f"reference trajectory that does not deserialize ({type(exc).__name__})") from None
    n = len(joints)
    if tuple(msg.joint_names) != tuple(joints):
        raise ValueError(f"reference trajectory for {', '.join(msg.joint_names) or 'no joints'}; "
                         f"expected {', '.join(joints)}")
    points = msg.points
    if not points:
        raise ValueError("reference trajectory with no points")
    for k, pt in enumerate(points):
        sizes = (len(pt.positions), len(pt.velocities), len(pt.accelerations))
        if sizes != (n,) * 3:
            raise ValueError(f"reference trajectory point {k} with {sizes[0]} positions, {sizes[1]} velocities "
                             f"and {sizes[2]} accelerations; {n} joints expected")
        t = pt.time_from_start
        if stamp_ns(t) != k * period_ns:
            raise ValueError(f"reference trajectory point {k} at {t.sec} s {t.nanosec} ns; at {k} control "
                             f"periods ({k * period_ns} ns) expected")
    whats = ("positions", "velocities", "accelerations")
    rows = [np.array([getattr(pt, what) for pt in points], dtype=float) for what in whats]
    for what, r in zip(whats, rows):
        if not np.isfinite(r).all():
            raise ValueError(f"reference trajectory {what}: not finite")
    return ReferenceTrajectory(*rows)


class RunReference:
    """The latched ``/reference/trajectory`` as a node takes it (raw): the first good one is the
    run's (sent before sample 0); one that differs from it later is refused through ``refuse``
    (one line, counted by the node's assembler), as is one that is no reference for ``joints``.
    ``trajectory`` is None until the run's has come."""

    def __init__(self, joints, period_ns: int, refuse):
        self.joints, self.period_ns, self.refuse = tuple(joints), period_ns, refuse
        self.trajectory: ReferenceTrajectory | None = None
        self._data: bytes | None = None

    def take(self, data: bytes) -> bool:
        """True if ``data`` is the run's reference, newly taken."""
        from arm_interfaces.topics import REFERENCE_TRAJECTORY

        if self._data is not None:
            if data != self._data:
                self.refuse(f"{REFERENCE_TRAJECTORY} message ignored: it differs from the run's, taken before")
            return False
        try:
            self.trajectory = read_trajectory(data, self.joints, self.period_ns)
        except ValueError as exc:
            self.refuse(f"{REFERENCE_TRAJECTORY} message ignored: {exc}")
            return False
        self._data = bytes(data)
        return True


_OBSERVATION = positional(Observation)


def decode_observation(state: JointStateData, reference: ReferenceTrajectory, values: Float64ArrayData | None,
                       period: float, period_ns: int) -> Observation:
    """The Observation of sample k rebuilt from its state (as the nodes read it:
    :class:`~arm_interfaces.cdr.JointStateReader`) and the run's reference
    (:func:`read_trajectory`). ``values`` None (a controller: it does not take
    /arm_status/values, and no law reads power or load) leaves power on and no load."""
    k = grid_sample(state.stamp_ns, period_ns)
    power, load = (True, False) if values is None else (values.data[1] == 1.0, values.data[2] == 1.0)
    ref, ref_next = reference.pair(k)
    return _OBSERVATION(k, k * period, np.array(state.position, dtype=float), np.array(state.velocity, dtype=float),
                        np.array(state.effort, dtype=float), ref, ref_next, power, load)


def decode_observation_without_state(k: int, reference: ReferenceTrajectory, values: Float64ArrayData,
                                     period: float) -> Observation:
    """The Observation of sample k from its /arm_status/values (power and load; ``k`` its checked
    sample index) and the run's reference, without the plant's state: the simulator's observation
    after :func:`~arm_interfaces.signals.without_state`, bit for bit, for the supervisor when no
    decision unit reads the state (it then takes no /joint_states)."""
    ref, ref_next = reference.pair(k)
    return _OBSERVATION(k, k * period, None, None, None, ref, ref_next, values.data[1] == 1.0,
                        values.data[2] == 1.0)


def settled_msg(t_ns: int, joints, scores) -> JointState:
    """The supervisor's completion signal of sample k (``/supervisor/settled``): every variant
    request of k is settled (answered, refused or given up on). ``name``: the joints decided on
    at k, in the decision unit's order; ``position``: each one's score (the classifier's raw
    output, NaN under the rule base), the one per-sample number of a decision."""
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(joints)
    msg.position = [float(s) for s in scores]
    return msg


class SettledEncoder:
    """:func:`settled_msg` serialized (:class:`~arm_interfaces.cdr.JointStateWriter`), as the
    supervisor sends it every sample: one writer per set of joints decided on."""

    def __init__(self):
        self._writers: dict[tuple, JointStateWriter] = {}

    def encode(self, t_ns: int, joints, scores) -> bytes:
        joints = tuple(joints)
        writer = self._writers.get(joints)
        if writer is None:
            writer = self._writers[joints] = JointStateWriter(joints, len(joints), 0, 0)
        return writer.write(t_ns, *([[float(s) for s in scores]] if joints else []))


def settled_sample(data: bytes, period_ns: int) -> int:
    """The sample k that a completion signal settles, read from its serialized form (the nodes
    that wait for it take it raw: its stamp is all they need, and a take without
    deserialization is what the signal costs them each sample). ValueError unless ``data``
    starts as a stamped message does: a known CDR encapsulation, then a stamp on the grid."""
    return grid_sample(read_stamp_ns(data, "settled signal"), period_ns)
