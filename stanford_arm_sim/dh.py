"""The Stanford arm's data: standard Denavit-Hartenberg table and link dynamics.

Kinematics from Stanford AIM-177, dynamics from Paul (1981) Tables 6.5/6.6 as
tabulated in Corke's `mdl_stanford`, with the errata corrected as described in
the project's `STANFORD_ARM.md` (COM offsets of links 2, 3, 5, 6 a factor of
ten smaller; link 5 Izz = 0.0026). SI units throughout (REP 103).
"""
from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class DHLink:
    """One row of the standard DH table plus the link's inertial data.

    ``theta`` is the joint variable of a revolute joint, or the fixed angle of a
    prismatic one; ``d`` likewise for a prismatic joint. Limits are joint-space
    (rad or m). ``com`` and ``inertia`` (principal moments about the COM) are in
    DH link frame i.
    """

    name: str
    kind: str  # "revolute" | "prismatic"
    theta: float
    d: float
    a: float
    alpha: float
    lower: float
    upper: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    motor_inertia: float


_deg = math.radians

STANFORD_DH: tuple[DHLink, ...] = (
    DHLink("joint_1", "revolute", 0.0, 0.412, 0.0, -math.pi / 2, _deg(-170), _deg(170),
           9.29, (0.0, 0.0175, -0.1105), (0.276, 0.255, 0.071), 0.953),
    DHLink("joint_2", "revolute", 0.0, 0.154, 0.0, math.pi / 2, _deg(-170), _deg(170),
           5.01, (0.0, -0.1054, 0.0), (0.108, 0.018, 0.100), 2.193),
    DHLink("joint_3", "prismatic", -math.pi / 2, 0.0, 0.0, 0.0, 0.3048, 1.27,
           4.25, (0.0, 0.0, -0.6447), (2.51, 2.51, 0.006), 0.782),
    DHLink("joint_4", "revolute", 0.0, 0.0, 0.0, -math.pi / 2, _deg(-170), _deg(170),
           1.08, (0.0, 0.092, -0.054), (0.002, 0.001, 0.001), 0.106),
    DHLink("joint_5", "revolute", 0.0, 0.0, 0.0, math.pi / 2, _deg(-90), _deg(90),
           0.630, (0.0, 0.0566, 0.003), (0.003, 0.0004, 0.0026), 0.097),
    DHLink("joint_6", "revolute", 0.0, 0.263, 0.0, 0.0, _deg(-170), _deg(170),
           0.51, (0.0, 0.0, 0.1554), (0.013, 0.013, 0.0003), 0.020),
)

GRAVITY = (0.0, 0.0, -9.81)


def joint_names(joints: int) -> tuple[str, ...]:
    """Names of the first ``joints`` joints (``joint_1`` ...)."""
    check_joint_count(joints)
    return tuple(link.name for link in STANFORD_DH[:joints])


def check_joint_count(joints: int) -> None:
    if joints not in (3, 6):
        raise ValueError(
            f"joints must be 3 (links 1-3, the dissertation's model) or 6 (with the wrist), got {joints!r}")


# The arm the graph runs and the URDF file describes: the first three joints of Table 2.1
# (the positioning joints of Ch. 3-5). Every node, trainer and study takes its joints from here.
ARM_JOINTS: tuple[str, ...] = joint_names(3)
