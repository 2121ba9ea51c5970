"""A recorded run read back as the engine's :class:`RunLog`, for metrics, plots and comparison.

Row k holds sample k: the state from ``/joint_states``, the reference from
point 0 of ``/reference``, power and load from ``/arm_status`` and, per joint,
the command each controller sent on ``/joint_commands`` for k. Duplicates of a
sample (re-sent by the simulator) collapse to one row.
"""
from __future__ import annotations

import numpy as np

from nn_controllers.engine import RunLog

from arm_interfaces import topics
from .bag import read_bag
from arm_interfaces.messages import sample_of, status_values


def run_log_from_bag(path, period: float = 0.01) -> RunLog:
    """The run in bag ``path`` (a lockstep or realtime run of ``arm_sim``)."""
    period_ns = int(round(period * 1e9))
    bag = read_bag(path)
    states = {sample_of(m.header.stamp, period_ns): m for _, m in bag.get(topics.JOINT_STATES, [])}
    if not states:
        raise ValueError(f"{path}: no {topics.JOINT_STATES} messages")
    names = tuple(next(iter(states.values())).name)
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
        k = sample_of(m.header.stamp, period_ns)
        if k < rows:
            p = m.points[0]
            log.ref_position[k], log.ref_velocity[k], log.ref_acceleration[k] = \
                p.positions, p.velocities, p.accelerations
    index = {name: i for i, name in enumerate(names)}
    for _, m in bag.get(topics.JOINT_COMMANDS, []):
        k = sample_of(m.header.stamp, period_ns)
        for name, effort in zip(m.name, m.effort):
            if k < rows and name in index:
                log.command[k, index[name]] = effort
    status = ""
    for _, m in bag.get(topics.ARM_STATUS, []):
        values = status_values(m)
        k = sample_of(m.header.stamp, period_ns)
        if k < rows and "power" in values:
            log.power[k], log.load[k] = values["power"] == "1", values["load"] == "1"
        status = m.status[0].message if m.status else status
        if values.get("error"):
            log.message = values["error"]
    log.status = status
    return log
