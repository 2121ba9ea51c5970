"""Controllers seen through a wrapper, for the Chapter 3 runs: the MRAC's recorded prediction error, sensor noise
on the measurements, and the voltage drive of a torque-commanding controller on the DC motor plant (2.32)-(2.33).
The engine only uses ``joints``, ``reset`` and ``step``; an unwrapped run and a recorded one are bit-identical."""
from __future__ import annotations

import dataclasses
import math

import numpy as np


class Proxy:
    """A controller seen through a wrapper: same joints, reset passed on."""

    def __init__(self, inner):
        self.inner = inner
        self.joints = inner.joints
        self.centralized = getattr(inner, "centralized", False)

    def reset(self, obs):
        self.inner.reset(obs)

    def step(self, obs):
        return self.inner.step(obs)


class Recorder(Proxy):
    """Pass-through that keeps the MRAC's a-priori prediction error per step."""

    def __init__(self, inner):
        super().__init__(inner)
        self.prediction_error = []

    def step(self, obs):
        out = self.inner.step(obs)
        self.prediction_error.append(float(out.diagnostics.get("prediction_error", math.nan)))
        return out


class SensorNoise:
    """Gaussian noise on the measured positions (sigma) and velocities (sqrt(2) sigma / T, a backward difference
    of the noisy position), the same draw for every controller at a sample, from a fixed seed."""

    def __init__(self, sigma: float, period: float, seed: int):
        self.sigma, self.sigma_v = sigma, math.sqrt(2.0) * sigma / period
        self.rng = np.random.default_rng(seed)
        self.k, self.draw = None, None

    def __call__(self, obs):
        if obs.k != self.k:
            n = len(obs.position)
            self.k = obs.k
            self.draw = (self.rng.normal(0.0, self.sigma, n), self.rng.normal(0.0, self.sigma_v, n))
        return dataclasses.replace(obs, position=obs.position + self.draw[0], velocity=obs.velocity + self.draw[1])


class Noisy(Proxy):
    def __init__(self, inner, noise: SensorNoise):
        super().__init__(inner)
        self.noise = noise

    def step(self, obs):
        return self.inner.step(self.noise(obs))


class VoltageDrive(Proxy):
    """A torque-commanding controller (computed torque, PID) on the DC motor plant: its torque is turned into the
    armature voltage that gives it at the measured velocity, by the motors' nominal model
    (:meth:`stanford_arm_sim.motor.DcMotors.voltage_for_torque`): an amplifier with back-e.m.f. compensation. The
    MRAC needs none: it learns the voltage-to-velocity model."""

    def __init__(self, inner, motors):
        super().__init__(inner)
        idx = list(inner.joints)
        self.gain, self.damping, self.idx = motors.gain[idx], motors.damping[idx], idx

    def step(self, obs):
        out = self.inner.step(obs)
        volts = (np.asarray(out.effort, dtype=float) + self.damping * obs.velocity[self.idx]) / self.gain
        return dataclasses.replace(out, effort=volts)
