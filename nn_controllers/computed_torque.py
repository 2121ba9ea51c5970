"""Computed-torque control with a deliberately wrong model (2.36, 3.19):

``u = H^(y)[y''_d + K_v (y'_d - y') + K_p (y_d - y)] + f^ + g^``

with ``H^ = (1 + inertia_error) H`` and, as in the dissertation, f + g not
computed from the measured state but replaced by a curve fitted along the
nominal motion: here the exact f + g evaluated on the reference
(``bias_model = reference``); ``measured`` uses the measured state instead.
"""
from __future__ import annotations

from dataclasses import dataclass

from stanford_arm_sim.arm import StanfordArm

from arm_interfaces.diagnostics import NoDiagnostics

from .base import ControlOutput, Controller
from .params import param


@dataclass(frozen=True)
class ComputedTorqueConfig:
    kp: float = param(100.0, "position gain K_p (1/s^2)", 0.0, 1e6)
    kv: float = param(20.0, "velocity gain K_v (1/s)", 0.0, 1e4)
    inertia_error: float = param(0.1, "relative error of the model inertia matrix H^ = (1+e) H", -0.9, 10.0)
    bias_model: str = param("reference", "where f^ + g^ is evaluated: on the reference or the measured state",
                            choices=("reference", "measured"))


class ComputedTorque(Controller):
    name = "computed_torque"
    config_type = ComputedTorqueConfig
    centralized = True
    diagnostics_type = NoDiagnostics

    def __init__(self, config, joints, n_joints, period):
        super().__init__(config, joints, n_joints, period)
        self.model = StanfordArm(joints=n_joints)

    def reset(self, obs) -> None:
        pass

    def step(self, obs) -> ControlOutput:
        c = self.config
        r = obs.reference
        q, v = obs.position, obs.velocity
        a = r.acceleration + c.kv * (r.velocity - v) + c.kp * (r.position - q)
        H = self.model.mass_matrix(q) * (1.0 + c.inertia_error)
        if c.bias_model == "reference":
            bias = self.model.nonlinear_effects(r.position, r.velocity)
        else:
            bias = self.model.nonlinear_effects(q, v)
        return ControlOutput(H @ a + bias, NoDiagnostics())
