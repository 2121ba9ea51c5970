"""The simulated plant: the Stanford arm under sampled, held commands (Sec. 2.3, 3.3.1).

:class:`ArmSimulation` is the one definition of a plant step used by the
in-process engine and by the ``arm_sim`` node: :meth:`observe` gives the
controllers sample k, :meth:`advance` holds the command vector over one
control period T (RK4 substeps of ``integration_step``), applying the
scenario's events, effort saturation and joint end stops, and refusing any
non-finite command. Configuration (:class:`PlantConfig`) is immutable; the
changing part is :class:`PlantState`.

Sensor noise (off by default): ``position_noise`` and ``velocity_noise`` are
standard deviations per joint of Gaussian noise added to what
:meth:`ArmSimulation.observe` shows the controllers, never to the state the
plant integrates. The draws come from ``noise_seed`` alone: one row of
standard normals per sample k (positions, then velocities), drawn when the
simulation is built, so sample k's noise is the same however often or in
whichever order it is observed, in-process or on the graph.

``PlantConfig.actuator`` says what a command is: ``torque`` (default) - the
joint torques (forces) themselves, the arm driven without actuator dynamics;
``dc_motor`` - the armature voltages of the joints' DC motors ((2.32)-(2.33),
:mod:`.motor`): the voltage is held over the period, the back e.m.f. acts
inside it (a velocity-dependent damping integrated with the arm), the limits
are the amplifier's voltage limits, and a power failure opens the armature
circuit (no current, no torque: only the friction B_v acts).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .arm import Payload, StanfordArm
from .integrator import prepare, rk4_hold
from .motor import ACTUATORS, STANFORD_MOTORS, DcMotors
from .scenario import Scenario
from arm_interfaces.records import positional
from arm_interfaces.signals import Observation, ReferenceTrajectory


# Bounds of the sampling (the ranges arm_sim and the controller nodes declare).
MIN_CONTROL_PERIOD, MAX_CONTROL_PERIOD = 1e-4, 1.0
MIN_INTEGRATION_STEP = 1e-5
MAX_SUBSTEPS = 1000


@dataclass(frozen=True)
class PlantConfig:
    """Sampling and physical settings of the simulated plant (SI units)."""

    control_period: float = 0.01
    integration_step: float = 0.0025
    friction: tuple[float, ...] = (0.0, 0.0, 0.0)
    effort_limits: tuple[float, ...] | None = None  # None: the URDF's limits (dc_motor: the voltage limits)
    position_noise: tuple[float, ...] | None = None  # std per joint (rad, m) of the observed position; None: off
    velocity_noise: tuple[float, ...] | None = None  # std per joint (rad/s, m/s) of the observed velocity; None: off
    noise_seed: int = 0                              # seeds the sensor noise, the only source of its draws
    actuator: str = "torque"                         # torque | dc_motor: what a command is
    motors: DcMotors = STANFORD_MOTORS               # the motors' constants (dc_motor only)

    def validate(self) -> "PlantConfig":
        if not (np.isfinite(self.control_period) and self.control_period > 0):
            raise ValueError(f"control_period must be a positive number of seconds, got {self.control_period!r}")
        if not (np.isfinite(self.integration_step) and self.integration_step > 0):
            raise ValueError(f"integration_step must be positive, got {self.integration_step!r}")
        # The nodes' declared ranges (arm_sim, the controllers), and a bound on the RK4 work of
        # one sample: an integration step of 1e-9 s would make every sample 10^7 steps.
        if not MIN_CONTROL_PERIOD <= self.control_period <= MAX_CONTROL_PERIOD:
            raise ValueError(f"control_period must be {MIN_CONTROL_PERIOD} to {MAX_CONTROL_PERIOD} s, "
                             f"got {self.control_period!r}")
        if self.integration_step < MIN_INTEGRATION_STEP:
            raise ValueError(f"integration_step must be at least {MIN_INTEGRATION_STEP} s, got "
                             f"{self.integration_step!r}")
        if self.control_period / self.integration_step > MAX_SUBSTEPS + 1e-9:
            raise ValueError(f"integration_step {self.integration_step!r} makes more than {MAX_SUBSTEPS} RK4 "
                             f"steps per control period ({self.control_period!r} s)")
        ratio = self.control_period / self.integration_step
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"control_period ({self.control_period}) must be a whole multiple of integration_step "
                f"({self.integration_step})")
        if any(not np.isfinite(f) or f < 0 for f in self.friction):
            raise ValueError(f"friction coefficients must be finite and >= 0, got {self.friction!r}")
        if self.effort_limits is not None and any(not e > 0 for e in self.effort_limits):
            raise ValueError(f"effort_limits must be positive, got {self.effort_limits!r}")
        for name in ("position_noise", "velocity_noise"):
            std = getattr(self, name)
            if std is not None and any(not (np.isfinite(x) and x >= 0) for x in std):
                raise ValueError(f"{name} must be finite standard deviations >= 0, got {std!r}")
        if isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, (int, np.integer)) \
                or self.noise_seed < 0:
            raise ValueError(f"noise_seed must be a whole number >= 0, got {self.noise_seed!r}")
        if self.actuator not in ACTUATORS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)}, got {self.actuator!r}")
        if not isinstance(self.motors, DcMotors):
            raise ValueError(f"motors must be a DcMotors, got {type(self.motors).__name__}")
        return self

    @property
    def noisy(self) -> bool:
        """True if the observations carry sensor noise."""
        return any(any(std) for std in (self.position_noise, self.velocity_noise) if std is not None)

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.integration_step))

    @property
    def period_ns(self) -> int:
        return int(round(self.control_period * 1e9))


RUNNING, FINISHED, DIVERGED, FAILED = "running", "finished", "diverged", "failed"

# The most control steps one run may have (an hour at 10 ms): the reference and the
# logs are held in memory, about a kilobyte per sample.
MAX_STEPS = 360_000


def check_steps(scenario: Scenario, period: float) -> int:
    """The number of control steps of ``scenario`` at ``period``; ValueError unless 1..MAX_STEPS."""
    steps = scenario.steps(period)
    if steps < 1:
        raise ValueError(f"scenario {scenario.name}: duration {scenario.duration:g} s is shorter than one "
                         f"control period ({period:g} s); the run would have no step")
    if steps > MAX_STEPS:
        raise ValueError(f"scenario {scenario.name}: {scenario.duration:g} s at a control period of {period:g} s "
                         f"is {steps} steps; at most {MAX_STEPS} are allowed")
    return steps


@dataclass
class PlantState:
    """The mutable part of the plant: sample index, joint state and counters."""

    k: int
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    power: bool = True
    load: bool = False
    power_off_until: int = -1
    saturations: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=int))
    limit_hits: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=int))
    status: str = RUNNING
    message: str = ""


def _within(values, bounds) -> bool:
    """``|x| <= b`` for every pair (False for a NaN): the common-case test of a command, on floats
    (numpy's per-call overhead on three entries is several times the comparisons)."""
    for x, b in zip(values, bounds):
        if not abs(x) <= b:
            return False
    return True


def _inside(values, lower, upper) -> bool:
    """``lower <= x <= upper`` for every entry (False for a NaN), on floats as :func:`_within`."""
    for x, lo, hi in zip(values, lower, upper):
        if not lo <= x <= hi:
            return False
    return True


# Observation(k, t, position, velocity, effort, reference, reference_next, power, load), built without
# the frozen __init__'s per-field setattr (every sample).
_OBSERVATION = positional(Observation)


class ArmSimulation:
    """One run of a scenario on the three-joint Stanford arm."""

    def __init__(self, scenario: Scenario, config: PlantConfig | None = None):
        self.config = (config or PlantConfig()).validate()
        self.scenario = scenario
        self.arm = StanfordArm(joints=scenario.joints, friction=self.config.friction)
        self._motor = None
        if self.config.actuator == "dc_motor":
            motors = self.config.motors
            if motors.joints != scenario.joints:
                raise ValueError(f"the motor constants are for {motors.joints} joints, the scenario has "
                                 f"{scenario.joints}")
            base = np.array(self.config.friction, dtype=float)
            # (gain, damping with power, damping without: the open armature carries no current)
            self._motor = (motors.gain, base + motors.damping, base + np.asarray(motors.viscous, dtype=float))
            self.arm.effort_limit = np.array(motors.voltage_limit, dtype=float)
        if self.config.effort_limits is not None:
            if len(self.config.effort_limits) != scenario.joints:
                raise ValueError(f"effort_limits needs {scenario.joints} values")
            self.arm.effort_limit = np.array(self.config.effort_limits, dtype=float)
        self.joint_names = self.arm.joint_names
        self.steps = check_steps(scenario, self.config.control_period)
        self.reference = scenario.reference(self.config.control_period)
        r = self.reference
        self.trajectory = ReferenceTrajectory(r.position, r.velocity, r.acceleration)
        self._events = {}
        for ev in scenario.events(self.config.control_period):
            self._events.setdefault(ev.k, []).append(ev)
        self._substeps = self.config.substeps
        self._finite_limits = bool(np.isfinite(self.arm.lower).all() and np.isfinite(self.arm.upper).all())
        self._friction = self.config.friction if any(self.config.friction) else None
        if self._friction is not None:
            self._friction = np.array(self._friction, dtype=float)
        n = scenario.joints
        prepare(n)
        q0 = np.clip(scenario.initial_position, self.arm.lower, self.arm.upper)
        self.state = PlantState(k=0, position=q0, velocity=np.zeros(n), effort=np.zeros(n),
                                saturations=np.zeros(n, dtype=int), limit_hits=np.zeros(n, dtype=int))
        self._noise = self._draw_noise(n) if self.config.noisy else None
        self._apply_events(0)

    def _draw_noise(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity noise of every sample 0..N, rows k (see the module docstring)."""
        cfg = self.config
        std = []
        for name in ("position_noise", "velocity_noise"):
            value = getattr(cfg, name)
            value = np.zeros(n) if value is None else np.array(value, dtype=float)
            if value.shape != (n,):
                raise ValueError(f"{name} needs {n} values, got {getattr(cfg, name)!r}")
            std.append(value)
        # Row k holds sample k's draws, positions first: the order of successive
        # rng.normal(0, std, n) calls, positions then velocities, sample after sample.
        z = np.random.default_rng(int(cfg.noise_seed)).standard_normal((self.steps + 1, 2, n))
        return z[:, 0] * std[0], z[:, 1] * std[1]

    @property
    def done(self) -> bool:
        return self.state.k >= self.steps or self.state.status != RUNNING

    def time(self, k: int) -> float:
        return k * self.config.control_period

    def observe(self) -> Observation:
        """What the controllers see at the current sample k."""
        s = self.state
        k = s.k
        ref, ref_next = self.trajectory.pair(k)
        if self._noise is None:
            position, velocity = s.position.copy(), s.velocity.copy()
        else:                        # new arrays: the state itself stays noise-free
            row = min(k, len(self._noise[0]) - 1)
            position, velocity = s.position + self._noise[0][row], s.velocity + self._noise[1][row]
        return _OBSERVATION(k, k * self.config.control_period, position, velocity, s.effort.copy(),
                            ref, ref_next, s.power, s.load)

    def _apply_events(self, k: int) -> None:
        s = self.state
        for ev in self._events.get(k, ()):
            if ev.kind == "grasp":
                self.arm.attach_payload(Payload.cube(ev.mass, ev.side))
                s.load = True
            elif ev.kind == "release":
                self.arm.detach_payload()
                s.load = False
            elif ev.kind == "power_failure":
                s.power_off_until = k + ev.samples
        s.power = not (k < s.power_off_until)

    def advance(self, command) -> None:
        """Hold ``command`` (one effort per joint) over [t_k, t_k+1) and move to sample k+1.

        Raises ValueError for a command of the wrong size or with a non-finite
        entry: the plant never integrates a NaN. Efforts beyond the limits are
        clipped and counted; a joint reaching a limit stops there (end stop,
        counted); a non-finite state ends the run as ``diverged``.
        """
        s = self.state
        if s.status != RUNNING:
            raise RuntimeError(f"the run has ended ({s.status}: {s.message})")
        u = np.array(command, dtype=float)  # a copy: state.effort must not alias the caller's buffer
        if u.shape != s.position.shape:
            raise ValueError(f"command must have {len(s.position)} efforts, got shape {u.shape}")
        arm = self.arm
        limit = arm.effort_limit
        # One test for the common case, finite and within the limits (NaN compares False).
        ul, bounds = u.tolist(), limit.tolist()
        if not _within(ul, bounds):
            if not all(map(math.isfinite, ul)):
                raise ValueError(f"non-finite command {ul} refused")
            # np.clip(u, -limit, limit) and the count of np.abs(u) > limit, on floats (a sliding-mode
            # law saturates most samples): the same values for finite entries.
            counts, clipped = s.saturations, []
            for i, (x, b) in enumerate(zip(ul, bounds)):
                if x < -b or x > b:
                    counts[i] += 1
                    x = -b if x < -b else b
                clipped.append(x)
            u = np.array(clipped)
        if not s.power:
            u = np.zeros_like(u)
        if self._motor is None:
            q, v = rk4_hold(arm.model, arm.data, s.position, s.velocity, u,
                            self.config.integration_step, self._substeps, self._friction)
        else:
            # The voltage is held; the back e.m.f. is a damping integrated with the arm.
            gain, damping_on, damping_off = self._motor
            q, v = rk4_hold(arm.model, arm.data, s.position, s.velocity, gain * u,
                            self.config.integration_step, self._substeps, damping_on if s.power else damping_off)
        # The common case in one test: inside finite limits (so finite) and a finite velocity.
        ql, vl, lower, upper = q.tolist(), v.tolist(), arm.lower.tolist(), arm.upper.tolist()
        if not (self._finite_limits and _inside(ql, lower, upper) and all(map(math.isfinite, vl))):
            if not (all(map(math.isfinite, ql)) and all(map(math.isfinite, vl))):
                s.status, s.message = DIVERGED, f"non-finite plant state at sample {s.k + 1}"
                return
            # An end stop: the joint stays at the limit and loses the velocity into it (np.clip of q,
            # and v zeroed where it points beyond, on floats: an end stop can last many samples).
            hits = [x < lo or x > hi for x, lo, hi in zip(ql, lower, upper)]
            if any(hits):
                s.limit_hits += hits
                q = np.array([lo if x < lo else (hi if x > hi else x) for x, lo, hi in zip(ql, lower, upper)])
                v = np.array([0.0 if (x < lo and w < 0) or (x > hi and w > 0) else w
                              for x, w, lo, hi in zip(ql, vl, lower, upper)])
        s.position, s.velocity, s.effort = q, v, u
        s.k += 1
        self._apply_events(s.k)
        if s.k >= self.steps:
            s.status = FINISHED
