"""Independent-joint PID (Sec. 2.4.1), the classical decentralized baseline.

Discrete form at sample k with e = y_d - y:
``u(k) = K_p e(k) + K_i T sum_{j<=k} e(j) + K_d (y'_d(k) - y'(k))``;
the integral is clamped to +-``integral_limit`` (anti-windup).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm_interfaces.diagnostics import PidDiagnostics

from .base import ControlOutput, Controller, control_output
from .params import param

_RECORD = PidDiagnostics.positional()   # PidDiagnostics(error)


@dataclass(frozen=True)
class PidConfig:
    kp: float = param(900.0, "proportional gain (N m/rad or N/m)", 0.0, 1e6)
    ki: float = param(2000.0, "integral gain (N m/(rad s) or N/(m s))", 0.0, 1e7)
    kd: float = param(120.0, "derivative gain on the velocity error (N m s/rad or N s/m)", 0.0, 1e5)
    integral_limit: float = param(1.0, "clamp of the integrated error (rad s or m s)", 0.0, 1e3)


class Pid(Controller):
    name = "pid"
    config_type = PidConfig
    diagnostics_type = PidDiagnostics

    def reset(self, obs) -> None:
        self.integral = 0.0

    def step(self, obs) -> ControlOutput:
        j = self.joints[0]
        c = self.config
        # Python floats: the same IEEE double arithmetic as numpy's scalars, a fraction of the overhead.
        e = float(obs.reference.position[j]) - float(obs.position[j])
        de = float(obs.reference.velocity[j]) - float(obs.velocity[j])
        self.integral = min(max(self.integral + self.period * e, -c.integral_limit), c.integral_limit)
        u = c.kp * e + c.ki * self.integral + c.kd * de
        return control_output(np.array([u]), _RECORD(e))
