"""What the plant shows its controllers at each sample: the observation.

One :class:`Observation` per sample k is the whole input of a control step,
in the in-process engine and in the ROS graph alike (the nodes rebuild it from
``/joint_states`` and ``/reference``, the supervisor with power and load from
``/arm_status/values``, bit for bit).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
