"""A recorded run read back as the engine's :class:`RunLog`, for metrics, plots and comparison.

Row k holds sample k: the state from ``/joint_states``, the reference from
point 0 of ``/reference``, power and load from ``/arm_status`` and, per joint,
the command each controller sent on ``/joint_commands`` for k. Duplicates of a
sample (re-sent by the simulator) collapse to one row.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from nn_controllers.engine import RunLog

from arm_interfaces import topics
from .bag import read_bag
from arm_interfaces.messages import sample_of, status_values


def _on_grid(m, period_ns: int):
    try:
        return sample_of(m.header.stamp, period_ns)
    except (ValueError, AttributeError, TypeError):
        return None


def _state_shape_ok(m, n: int) -> bool:
    return (len(m.name) == n and len(m.position) == n and len(m.velocity) == n and len(m.effort) == n)


def read_run_from_bag(path, period: float = 0.01) -> tuple[RunLog, int]:
    """The run in bag ``path`` and how many ``/joint_states`` messages were skipped as not the
    simulator's (see :func:`run_log_from_bag`)."""
    period_ns = int(round(period * 1e9))
    bag = read_bag(path)
    # The simulator's /joint_states: on the sampling grid, one name and three values per joint,
    # under the joint names most such messages carry. Anything else (another node publishing on
    # the topic, a second simulator on the domain) is skipped and counted; a second message for a
    # sample is kept only if it repeats the first (the simulator re-sends a sample unchanged).
    candidates = [(k, m) for k, m in ((_on_grid(m, period_ns), m) for _, m in bag.get(topics.JOINT_STATES, []))
                  if k is not None and len(m.name) > 0 and _state_shape_ok(m, len(m.name))]
    if not candidates:
        raise ValueError(f"{path}: no {topics.JOINT_STATES} messages of the simulator")
    names = Counter(tuple(m.name) for _, m in candidates).most_common(1)[0][0]
    states: dict[int, object] = {}
    foreign = len(bag.get(topics.JOINT_STATES, [])) - len(candidates)
    for k, m in candidates:
        if tuple(m.name) != names:
            foreign += 1
        elif k not in states:
            states[k] = m
        elif (list(states[k].position), list(states[k].velocity), list(states[k].effort)) != \
                (list(m.position), list(m.velocity), list(m.effort)):
            foreign += 1
    rows = max(states) + 1
    n = len(names)
    log = RunLog(joint_names=names, period=period, t=np.arange(rows) * period,
                 position=np.full((rows, n), np.nan), velocity=np.full((rows, n), np.nan),
                 effort=np.full((rows, n), np.nan), command=np.full((rows, n), np.nan),
                 ref_position=np.full((rows, n), np.nan), ref_velocity=np.full((rows, n), np.nan),
                 ref_acceleration=np.full((rows, n), np.nan), power=np.ones(rows, dtype=bool),
                 load=np.zeros(rows, dtype=bool))
    for k, m in states.items():
        log.position[k], log.velocity[k], log.effort[k] = m.position, m.velocity, m.effort
    for _, m in bag.get(topics.REFERENCE, []):
        k = _on_grid(m, period_ns)
        if k is not None and k < rows and m.points:
            p = m.points[0]
            if len(p.positions) == len(p.velocities) == len(p.accelerations) == n:
                log.ref_position[k], log.ref_velocity[k], log.ref_acceleration[k] = \
                    p.positions, p.velocities, p.accelerations
    index = {name: i for i, name in enumerate(names)}
    for _, m in bag.get(topics.JOINT_COMMANDS, []):
        k = _on_grid(m, period_ns)
        if k is None or k >= rows or len(m.name) != len(m.effort):
            continue
        for name, effort in zip(m.name, m.effort):
            if name in index:
                log.command[k, index[name]] = effort
    status = ""
    for _, m in bag.get(topics.ARM_STATUS, []):
        k = _on_grid(m, period_ns)
        if k is None or not m.status or m.status[0].name != topics.SIM_NODE:
            continue
        values = status_values(m)
        if k < rows and "power" in values:
            log.power[k], log.load[k] = values["power"] == "1", values["load"] == "1"
        status = m.status[0].message
        if values.get("error"):
            log.message = values["error"]
    log.status = status
    return log, foreign


def run_log_from_bag(path, period: float = 0.01) -> RunLog:
    """The run in bag ``path`` (a lockstep or realtime run of ``arm_sim``).

    Messages that cannot be the simulator's - off the sampling grid, short
    arrays, other joint names, a different second message for a sample - are
    skipped (:func:`read_run_from_bag` counts them).
    """
    return read_run_from_bag(path, period)[0]
