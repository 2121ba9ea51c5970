"""Rigid-body dynamics of the Stanford arm, ``tau = H(y) y'' + f(y, y') + g(y)`` (2.14).

Pinocchio does the work (RNEA, CRBA, ABA on the URDF of :mod:`.urdf`); the motor
inertias J_m (gear ratio 1) enter as joint armature, i.e. on the diagonal of H,
which is how the actuator model (2.32-2.33) folds into (2.14). Viscous friction
``B_v y'`` is subtracted from the applied torque.

A :class:`StanfordArm` owns one Pinocchio ``Model`` and one ``Data``: it is not
shared between threads. Grasping a payload changes the inertia of the last
link (:meth:`attach_payload`), as the unknown-load experiments require.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from .dh import GRAVITY, STANFORD_DH, check_joint_count, joint_names
from .urdf import DEFAULT_EFFORT_LIMITS, stanford_arm_urdf


@dataclass(frozen=True)
class Payload:
    """A rigid load held at the origin of the last DH frame (the gripper).

    ``com`` is in that frame; ``inertia`` is the 3x3 rotational inertia about
    the COM. :meth:`cube` builds the dissertation's unknown load.
    """

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[tuple[float, float, float], ...] = ((0.0,) * 3,) * 3

    @staticmethod
    def cube(mass: float, side: float) -> "Payload":
        """A homogeneous cube centred on the gripper: I = m s^2 / 6 on each axis."""
        if not (mass > 0 and side > 0):
            raise ValueError(f"payload mass and side must be positive, got {mass}, {side}")
        i = mass * side * side / 6.0
        return Payload(mass, (0.0, 0.0, 0.0), ((i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)))


@lru_cache(maxsize=None)
def _model(joints: int, motor_inertia: bool) -> tuple[str, pin.Model]:
    """The URDF text and the model built from it, with the project's gravity and the motor inertias
    as armature: built once per process; each arm copies the model (``pin.Model(template)``, a deep
    copy), which costs a tenth of parsing the URDF. Never handed out itself."""
    urdf = stanford_arm_urdf(joints)
    model = pin.buildModelFromXML(urdf)
    model.gravity.linear = np.array(GRAVITY)
    if motor_inertia:
        model.armature = np.array([link.motor_inertia for link in STANFORD_DH[:joints]])
    return urdf, model


class StanfordArm:
    """The first ``joints`` joints (3 or 6) of the Stanford arm.

    All arrays are numpy float64 in SI units, joint order ``joint_1 ...``.
    """

    def __init__(self, joints: int = 3, friction=None, motor_inertia: bool = True):
        check_joint_count(joints)
        self.joints = joints
        self.joint_names = joint_names(joints)
        self.urdf, template = _model(joints, motor_inertia)
        model = pin.Model(template)     # a copy (grasping changes its inertias), not a parse of the URDF
        self.model = model
        self.data = model.createData()
        self.friction = np.zeros(joints) if friction is None else np.asarray(friction, dtype=float).copy()
        if self.friction.shape != (joints,) or np.any(self.friction < 0) or not np.all(np.isfinite(self.friction)):
            raise ValueError(f"friction must be {joints} finite non-negative viscous coefficients, got {friction!r}")
        self.lower = np.array(model.lowerPositionLimit)
        self.upper = np.array(model.upperPositionLimit)
        self.effort_limit = np.array(DEFAULT_EFFORT_LIMITS[:joints])
        self._last_joint = model.njoints - 1
        self._bare_inertia = model.inertias[self._last_joint].copy()
        # Placement of DH frame n (the gripper) in the last joint's frame.
        self._tool = model.frames[model.getFrameId(f"link_{joints}")].placement.copy()
        self.payload: Payload | None = None

    # -- dynamics -----------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """H(y): joint-space inertia matrix including armature, symmetric."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    def inertia_row(self, q, j: int) -> list[float]:
        """Row ``j`` of H(y) (including armature) as floats: the CRBA's upper triangle read
        symmetrically, without forming the full matrix (a per-joint controller needs one row)."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return [float(M[min(i, j), max(i, j)]) for i in range(self.joints)]

    def gravity(self, q) -> np.ndarray:
        """g(y): the torques that hold the arm still at ``q``."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, dtype=float)).copy()

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """f(y, y') + g(y): Coriolis, centrifugal and gravity torques (no friction)."""
        return pin.nonLinearEffects(self.model, self.data, np.asarray(q, dtype=float),
                                    np.asarray(v, dtype=float)).copy()

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """tau = H a + f + g + B_v v (RNEA plus armature and viscous friction)."""
        q, v, a = (np.asarray(x, dtype=float) for x in (q, v, a))
        return pin.rnea(self.model, self.data, q, v, a) + self.friction * v

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """y'' = H^-1 (tau - B_v v - f - g) by the articulated-body algorithm."""
        q, v, tau = (np.asarray(x, dtype=float) for x in (q, v, tau))
        return pin.aba(self.model, self.data, q, v, tau - self.friction * v)

    # -- kinematics ---------------------------------------------------------
    def tool_position(self, q) -> np.ndarray:
        """Position of the origin of the last DH frame in the base frame (m)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return (self.data.oMi[self._last_joint] * self._tool).translation.copy()

    # -- payload ------------------------------------------------------------
    def attach_payload(self, payload: Payload) -> None:
        """Grasp ``payload``: the last link's inertia becomes link + load."""
        load = pin.Inertia(payload.mass, np.array(payload.com), np.array(payload.inertia, dtype=float))
        self.model.inertias[self._last_joint] = self._bare_inertia + self._tool.act(load)
        self.payload = payload

    def detach_payload(self) -> None:
        """Release the payload: the last link's own inertia again."""
        self.model.inertias[self._last_joint] = self._bare_inertia.copy()
        self.payload = None
