"""The joint actuators as armature-controlled DC motors ((2.32)-(2.33), Sec. 2.3; optional).

In the dissertation the control signal of joint i is the armature voltage
u_i of a DC motor ("the control section calculates the armature voltages",
Sec. 3.3.1), geared to its joint with transmission ratio N_i. With the
armature inductance neglected (as (2.32) does), the armature current is
``i = (u - K_b N y') / R_m``, and the torque (force, on the prismatic joint)
the motor delivers at the joint is::

    tau = N K_t i - B_v y' = (N K_t / R_m) u - (N^2 K_t K_b / R_m + B_v) y'
        = gain u - damping y'

so the actuator is a voltage-to-torque gain in series with a viscous damping
that the back e.m.f. adds to the joint's own friction B_v. The motor inertia
J_m, reflected to the joint (N^2 J_m), is already in the arm model as joint
armature (the "motor inertia, gear 1" of STANFORD_ARM.md; (2.33): J_i =
J_m,i + h_ii), so it is not added again here.

The seed gives no motor constants; :data:`STANFORD_MOTORS` are assumptions
(docs/decisions.md, "DC motor model of the plant"). Everything is in SI
units; joint 3 is prismatic, so its ratio is in rad/m and its gain in N/V.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DcMotors:
    """Constants of the joints' motors, one entry per joint (validated on construction)."""

    torque_constant: tuple[float, ...]    # K_t, N m/A
    back_emf: tuple[float, ...]           # K_b, V s/rad (= K_t in SI for an ideal motor)
    resistance: tuple[float, ...]         # R_m, ohm
    ratio: tuple[float, ...]              # N: motor rad per joint rad (joint 3: per m)
    viscous: tuple[float, ...]            # B_v of motor shaft and joint, at the joint (N m s/rad; N s/m)
    voltage_limit: tuple[float, ...]      # the amplifier's output limit, V

    def __post_init__(self):
        n = len(self.torque_constant)
        for name in ("torque_constant", "back_emf", "resistance", "ratio", "viscous", "voltage_limit"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise ValueError(f"motor {name} must be {n} finite values, got {getattr(self, name)!r}")
            if name == "viscous" and np.any(v < 0):
                raise ValueError(f"motor viscous friction must be >= 0, got {getattr(self, name)!r}")
            if name != "viscous" and np.any(v <= 0):
                raise ValueError(f"motor {name} must be > 0, got {getattr(self, name)!r}")

    @property
    def joints(self) -> int:
        return len(self.torque_constant)

    @property
    def gain(self) -> np.ndarray:
        """N K_t / R_m: joint torque per armature volt at standstill (N m/V; N/V)."""
        return np.asarray(self.ratio) * np.asarray(self.torque_constant) / np.asarray(self.resistance)

    @property
    def emf_damping(self) -> np.ndarray:
        """N^2 K_t K_b / R_m: the viscous damping the back e.m.f. puts on the joint."""
        n = np.asarray(self.ratio)
        return n * n * np.asarray(self.torque_constant) * np.asarray(self.back_emf) / np.asarray(self.resistance)

    @property
    def damping(self) -> np.ndarray:
        """Back e.m.f. damping plus B_v: tau = gain u - damping y'."""
        return self.emf_damping + np.asarray(self.viscous, dtype=float)

    def torque(self, voltage, velocity) -> np.ndarray:
        """Joint torque (force) for armature voltages ``voltage`` at joint velocities ``velocity``."""
        return self.gain * np.asarray(voltage, dtype=float) - self.damping * np.asarray(velocity, dtype=float)

    def current(self, voltage, velocity) -> np.ndarray:
        """Armature current (A): (u - K_b N y') / R_m."""
        emf = np.asarray(self.back_emf) * np.asarray(self.ratio) * np.asarray(velocity, dtype=float)
        return (np.asarray(voltage, dtype=float) - emf) / np.asarray(self.resistance)

    def voltage_for_torque(self, torque, velocity) -> np.ndarray:
        """The voltage that makes the joint torque ``torque`` at ``velocity`` (the inverse of
        :meth:`torque`): how a torque-commanding controller drives these motors."""
        return (np.asarray(torque, dtype=float) + self.damping * np.asarray(velocity, dtype=float)) / self.gain

    def steady_speed(self, voltage, load=0.0) -> np.ndarray:
        """Closed-form steady velocity under constant ``voltage`` against a constant ``load`` torque."""
        return (self.gain * np.asarray(voltage, dtype=float) - np.asarray(load, dtype=float)) / self.damping


# Assumed constants for the Stanford arm's first three joints (docs/decisions.md): small DC servo
# motors (K_t = K_b = 0.05 N m/A, R_m = 1 ohm) behind 100:1 reductions on the revolute joints and a
# 200 rad/m drive (31 mm per motor turn) on the boom, a 40 V amplifier. Then the stall torque at
# 40 V is the URDF's effort limit (200 N m, 200 N m, 400 N), the reflected rotor inertia N^2 J_m
# ~ 1 kg m^2 for J_m ~ 1e-4 kg m^2 is of the order of the table's armature, the no-load speed is
# 8 rad/s (4 m/s), and the back e.m.f. damps the joints with 25 N m s/rad (100 N s/m).
STANFORD_MOTORS = DcMotors(
    torque_constant=(0.05, 0.05, 0.05),
    back_emf=(0.05, 0.05, 0.05),
    resistance=(1.0, 1.0, 1.0),
    ratio=(100.0, 100.0, 200.0),
    viscous=(1.0, 1.0, 5.0),
    voltage_limit=(40.0, 40.0, 40.0),
)

ACTUATORS = ("torque", "dc_motor")
