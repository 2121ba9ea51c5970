"""Decentralized MRAC (Ch. 3): DRAFT"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import ControlOutput, Controller, register
from .params import param
from .rls import Rls
from .subsystem_models import A1, B0, History, regressor, subsystem_model

VARIANTS = (1, 2, 3)
SWITCH_MODES = ("scratch", "inherit", "parallel")


@dataclass(frozen=True)
class MracConfig:
    variant: int = param(2, "subsystem model the control is built on: 1 (11 parameters), 2 (3), 3 (7)", 1, 3)
    switch_mode: str = param("parallel", "how a variant's estimator starts when switched to",
                             choices=SWITCH_MODES)
    position_gain: float = param(34.0, "c of (3.1) in SI units, 1/s (the scan's per-sample c is c T)",
                                 0.0, 1000.0)
    d1: float = param(0.0, "D(d^-1) = 1 + d1 d^-1 + d2 d^-2, the velocity error dynamics", -2.0, 2.0)
    d2: float = param(0.0, "second coefficient of D(d^-1)", -1.0, 1.0)
    forgetting: float = param(0.98, "RLS forgetting factor lambda of (3.18)", 0.5, 1.0)
    initial_gain: float = param(1e4, "RLS initial gain F(0) = f0 I", 1e-6, 1e12)
    trace_ratio: float = param(1.0, "bound of trace(F) as a multiple of trace(F(0))", 1e-6, 1e6)
    b0_initial: float = param(3e-3, "initial estimate of b_0", 1e-9, 1.0)
    a1_initial: float = param(1.0, "initial estimate of a_1", -2.0, 2.0)
    b0_min: float = param(2e-4, "floor of |b^_0| in the control law", 1e-12, 1.0)

    def validate(self) -> None:
        # Roots of z^2 + d1 z + d2 inside the unit circle (Jury): |d2| < 1, |d1| < 1 + d2.
        if not (abs(self.d2) < 1 and abs(self.d1) < 1 + self.d2):
            raise ValueError(f"D(d^-1) = 1 + {self.d1} d^-1 + {self.d2} d^-2 is not stable; "
                             "choose |d2| < 1 and |d1| < 1 + d2 (d1 = d2 = 0 is deadbeat)")


@register
class Mrac(Controller):
    name = "mrac"
    config_type = MracConfig

    def __init__(self, config, joints, n_joints, period):
        super().__init__(config, joints, n_joints, period)
        self.models = {v: subsystem_model(v, self.joints[0], n_joints) for v in VARIANTS}
        self._pending = None

    # -- estimators ----------------------------------------------------------
    def _theta0(self, v):
        m = self.models[v]
        theta = np.zeros(m.size)
        theta[B0], theta[A1] = self.config.b0_initial, self.config.a1_initial
        return theta

    def _estimator(self, v):
        c = self.config
        n = self.models[v].size
        return Rls(n, self._theta0(v), c.initial_gain, c.forgetting, c.trace_ratio * n * c.initial_gain)

    def reset(self, obs) -> None:
        self.variant = self.config.variant
        self._pending = None
        self.history = History(self.n_joints)
        self.estimators = {v: self._estimator(v) for v in VARIANTS}
        self.phi_prev = None
        self.desired = np.zeros(2)   # y'_d(k), y'_d(k-1): the past of D y'_d
        self.last_command = 0.0

    def set_variant(self, v) -> None:
        """Switch to model ``v`` at the next :meth:`step`."""
        if isinstance(v, bool) or v not in VARIANTS:
            raise ValueError(f"variant must be 1, 2 or 3 (the subsystem models of Sec. 3.2), got {v!r}")
        self._pending = int(v)

    def reconfigure(self, config) -> None:
        super().reconfigure(config)
        for v, est in self.estimators.items():
            est.forgetting = config.forgetting
            est.trace_max = config.trace_ratio * est.n * config.initial_gain
        if config.variant != self.variant:
            self.set_variant(config.variant)

    def _switch(self, new):
        old = self.variant
        mode = self.config.switch_mode
        if mode == "scratch":
            self.estimators[new] = self._estimator(new)
        elif mode == "inherit":
            src, dst = self.models[old], self.models[new]
            est = self._estimator(new)
            pairs = [(B0, B0), (A1, A1)]
            if src.constant is not None and dst.constant is not None:
                pairs.append((src.constant, dst.constant))
            for a, b in pairs:
                est.state.theta[b] = self.estimators[old].state.theta[a]
            self.estimators[new] = est
        self.variant = new

    def step(self, obs) -> ControlOutput:
        c = self.config
        i = self.joints[0]
        switched = False
        if self._pending is not None:
            if self._pending != self.variant:
                self._switch(self._pending)
                switched = True
            self._pending = None
        self.history.push(obs.position, obs.velocity)
        y_vel = float(obs.velocity[i])
        eps = 0.0
        if self.phi_prev is not None:
            u_applied = float(obs.effort[i])
            active = VARIANTS if c.switch_mode == "parallel" else (self.variant,)
            for v in active:
                phi = self.phi_prev[v]
                phi[0] = u_applied
                e = self.estimators[v].update(phi, y_vel)
                if v == self.variant:
                    eps = e
        self.phi_prev = {v: regressor(v, i, self.history) for v in VARIANTS}
        # (3.1): velocity reference with position feedback.
        yd_next = float(obs.reference_next.velocity[i]) + c.position_gain * (
            float(obs.reference.position[i]) - float(obs.position[i]))
        theta = self.estimators[self.variant].theta
        phi = self.phi_prev[self.variant]
        b0 = float(theta[B0])
        b0_used = math.copysign(max(abs(b0), c.b0_min), b0)
        vel = self.history.velocity[:, i]
        target = yd_next + c.d1 * (self.desired[0] - vel[0]) + c.d2 * (self.desired[1] - vel[1])
        u = (target - float(theta[1:] @ phi[1:])) / b0_used
        held = not math.isfinite(u)
        if held:
            u = self.last_command
        else:
            self.last_command = u
        if math.isfinite(yd_next):
            self.desired = np.array([yd_next, self.desired[0]])
        s = yd_next - float(theta[A1]) * y_vel - b0 * u
        diag = {"variant": self.variant, "a1": float(theta[A1]), "b0": b0, "prediction_error": eps,
                "command": u, "s": s, "held": held, "switched": switched}
        return ControlOutput(np.array([u]), diag)


@dataclass(frozen=True)
class Mrac1Config(MracConfig):
    variant: int = param(1, "subsystem model the control is built on: 1 (11 parameters), 2 (3), 3 (7)", 1, 3)


@dataclass(frozen=True)
class Mrac2Config(MracConfig):
    variant: int = param(2, "subsystem model the control is built on: 1 (11 parameters), 2 (3), 3 (7)", 1, 3)


@dataclass(frozen=True)
class Mrac3Config(MracConfig):
    variant: int = param(3, "subsystem model the control is built on: 1 (11 parameters), 2 (3), 3 (7)", 1, 3)


@register
class Mrac1(Mrac):
    name = "mrac1"
    config_type = Mrac1Config


@register
class Mrac2(Mrac):
    name = "mrac2"
    config_type = Mrac2Config


@register
class Mrac3(Mrac):
    name = "mrac3"
    config_type = Mrac3Config
