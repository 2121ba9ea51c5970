"""What the plant shows its controllers at each sample: the observation.

One :class:`Observation` per sample k is the whole input of a control step,
in the in-process engine and in the ROS graph alike (the nodes rebuild it from
``/joint_states`` and the latched ``/reference/trajectory``, the supervisor with
power and load from ``/arm_status/values``, bit for bit).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .records import positional


@dataclass(frozen=True)
class ReferencePoint:
    """Desired position, velocity and acceleration of every joint at one sample."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class Observation:
    """State of the plant at sample k and the reference at k and k+1.

    The discrete-time laws need one sample of look-ahead: (3.1) and (3.15) use
    ``y'_d(k+1)``. ``effort`` is the torque actually applied during the interval
    that ended at sample k (after saturation and power failures).
    """

    k: int
    t: float
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    reference: ReferencePoint
    reference_next: ReferencePoint
    power: bool
    load: bool


def without_state(obs: Observation) -> Observation:
    """``obs`` without the plant's state (``position``, ``velocity`` and ``effort`` None): what a
    decision unit that does not read it is handed (``rule_supervisor.base.Supervisor.reads_state``),
    in process and on the graph alike, so that a unit which reads it after all fails in both."""
    return Observation(obs.k, obs.t, None, None, None, obs.reference, obs.reference_next, obs.power, obs.load)


class ReferenceTrajectory:
    """Every sample's reference point, built once: row k of ``position``, ``velocity`` and
    ``acceleration`` is sample k's; past the last row, the last. The simulator's observation
    and a node's rebuilt one both take their pair (k, k+1) from here."""

    def __init__(self, position, velocity, acceleration):
        make = positional(ReferencePoint)
        # Rows as views, built once: a sample only indexes.
        self.points = list(map(make, position, velocity, acceleration))
        if not self.points:
            raise ValueError("a reference trajectory needs at least one point")
        self.last = len(self.points) - 1

    def pair(self, k: int) -> tuple[ReferencePoint, ReferencePoint]:
        """The reference at sample k and k+1: the one-sample look-ahead (3.1) and (3.15) use."""
        last = self.last
        return self.points[min(k, last)], self.points[min(k + 1, last)]
