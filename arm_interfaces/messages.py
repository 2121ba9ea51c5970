"""Translation between the core's arrays and the graph's messages, both ways.

The simulator encodes sample k with :func:`encode_sample`, a controller node
decodes it with :func:`decode_observation`; keeping both directions in one
module is what makes the rebuilt :class:`Observation` bit-identical to the one
the in-process engine hands its controllers (float64 all the way).
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from arm_interfaces.signals import Observation, ReferencePoint

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR}
# The most diagnostic values a status may carry (a controller sends about a dozen): a bound
# on the work a message from the wire can cause.
MAX_STATUS_VALUES = 256


def stamp(t_ns: int) -> Time:
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def sample_of(t: Time, period_ns: int) -> int:
    """The sample index k of a stamp t_k = k T; ValueError if it is not on the grid."""
    ns = stamp_ns(t)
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


def _point(p: ReferencePoint, from_start_ns: int) -> JointTrajectoryPoint:
    pt = JointTrajectoryPoint()
    pt.positions = [float(x) for x in p.position]
    pt.velocities = [float(x) for x in p.velocity]
    pt.accelerations = [float(x) for x in p.acceleration]
    pt.time_from_start = Duration(sec=int(from_start_ns // 1_000_000_000), nanosec=int(from_start_ns % 1_000_000_000))
    return pt


def reference_msg(names, t_ns: int, period_ns: int, now: ReferencePoint, nxt: ReferencePoint) -> JointTrajectory:
    """The reference at sample k and k+1 (the one-sample look-ahead (3.1) and (3.15) use)."""
    msg = JointTrajectory()
    msg.header.stamp = stamp(t_ns)
    msg.joint_names = list(names)
    msg.points = [_point(now, 0), _point(nxt, period_ns)]
    return msg


def status_msg(t_ns: int, name: str, level: str, message: str, values: dict) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp(t_ns)
    st = DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id="stanford_arm")
    st.values = [KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v)) for k, v in values.items()]
    msg.status = [st]
    return msg


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}


def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=stamp(t_ns))


def encode_sample(names, obs: Observation, period_ns: int, status: dict, level="ok", message="running"):
    """(JointState, JointTrajectory, DiagnosticArray, Clock) of sample k."""
    t_ns = obs.k * period_ns
    values = {"sample": obs.k, "power": int(obs.power), "load": int(obs.load)}
    values.update(status)
    return (joint_state(names, t_ns, obs.position, obs.velocity, obs.effort),
            reference_msg(names, t_ns, period_ns, obs.reference, obs.reference_next),
            status_msg(t_ns, "arm_sim", level, message, values),
            clock_msg(t_ns))


def _finite(values, what: str) -> None:
    # A few float64 elements per field: math.isfinite on each costs a tenth of numpy's array round trip.
    if not all(map(math.isfinite, values)):
        raise ValueError(f"{what}: not finite")


def check_sample_message(msg, joints) -> None:
    """ValueError unless ``msg`` is one of a sample's messages as the simulator and the
    controllers publish them for ``joints`` (their names): a state with exactly these names
    and one finite position, velocity and effort each; a reference for these joints with two
    points (k and k+1) of finite values; a status with one entry of at most
    :data:`MAX_STATUS_VALUES` values. Every size is compared before anything is read, so a
    forged message costs what its header costs."""
    n = len(joints)
    if isinstance(msg, JointState):
        sizes = (len(msg.name), len(msg.position), len(msg.velocity), len(msg.effort))
        if sizes != (n,) * 4:
            raise ValueError(f"joint state with {sizes[0]} names, {sizes[1]} positions, {sizes[2]} velocities "
                             f"and {sizes[3]} efforts; {n} joints expected")
        if tuple(msg.name) != tuple(joints):
            raise ValueError(f"joint state for {', '.join(msg.name)}; expected {', '.join(joints)}")
        for what in ("position", "velocity", "effort"):
            _finite(getattr(msg, what), f"joint state {what}")
    elif isinstance(msg, JointTrajectory):
        if len(msg.joint_names) != n or len(msg.points) != 2:
            raise ValueError(f"reference with {len(msg.joint_names)} joints and {len(msg.points)} points; "
                             f"{n} joints and 2 points (samples k and k+1) expected")
        if tuple(msg.joint_names) != tuple(joints):
            raise ValueError(f"reference for {', '.join(msg.joint_names)}; expected {', '.join(joints)}")
        for pt in msg.points:
            for what in ("positions", "velocities", "accelerations"):
                values = getattr(pt, what)
                if len(values) != n:
                    raise ValueError(f"reference point with {len(values)} {what}; {n} expected")
                _finite(values, f"reference {what}")
    elif isinstance(msg, DiagnosticArray):
        if len(msg.status) != 1 or len(msg.status[0].values) > MAX_STATUS_VALUES:
            raise ValueError(f"status with {len(msg.status)} entries "
                             f"({len(msg.status[0].values) if msg.status else 0} values); one entry of at most "
                             f"{MAX_STATUS_VALUES} values expected")
    else:
        raise ValueError(f"unexpected message type {type(msg).__name__}")


def _ref(pt: JointTrajectoryPoint) -> ReferencePoint:
    return ReferencePoint(np.array(pt.positions, dtype=float), np.array(pt.velocities, dtype=float),
                          np.array(pt.accelerations, dtype=float))


def decode_observation(state: JointState, ref: JointTrajectory, status: DiagnosticArray,
                       period: float, period_ns: int) -> Observation:
    """The Observation of sample k rebuilt from its three messages."""
    k = sample_of(state.header.stamp, period_ns)
    values = status_values(status)
    return Observation(k=k, t=k * period, position=np.array(state.position, dtype=float),
                       velocity=np.array(state.velocity, dtype=float), effort=np.array(state.effort, dtype=float),
                       reference=_ref(ref.points[0]), reference_next=_ref(ref.points[1]),
                       power=values.get("power", "1") == "1", load=values.get("load", "0") == "1")
