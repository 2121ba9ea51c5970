"""The Chapter 3 comparison (Sec. 3.3, Figs. 3.5-3.10, Table 3.1) as one command.

::

    python -m arm_studies.chapter3 --out docs/chapter3 --report docs/chapter3_report.md

runs computed torque (10 % inertia error), PID and the decentralized MRAC on
subsystem models 1, 2 and 3 ("controls 1-3") on every Chapter 3 motion with
the in-process engine (:mod:`.engine`, the closed loop the ROS graph runs),
and writes into ``--out``:

* ``table.md``: Table 3.1 reproduced - per scenario x controller the RMS and
  maximum position error of each joint and of the end effector, the learning
  time to the :data:`BAND` and the saturated samples per joint;
* ``metrics.json``: the inputs, every run's :func:`.experiment.run_metrics`,
  the verdict of every claim of Sec. 3.3-3.4.1 and the probes;
* ``<scenario>.png``: the end-effector error of the five controllers, a
  magnified panel (:func:`zoom_interval`) and the per-joint errors.

``--report`` writes the page that states, for each claim, whether this
implementation confirms it. Every verdict is computed from the measured
metrics by the ``claim_*`` functions below; only the paragraphs that explain a
claim that does not hold are hand-written (with their numbers filled in from
the probes), and they are printed only when the claim does not hold.

Definitions (the same text is on the report page):

* end-effector error: ``|p(y_d) - p(y)|``, p the forward kinematics of the
  first three joints; joint error ``e_i = y_d,i - y_i``; RMS and max over every
  sample of the run, the 0.2 s learning signal included;
* *best* in a motion: the lowest RMS end-effector error among the five
  controllers (a run that did not finish counts as the worst); *beats*: a
  lower RMS end-effector error;
* *learning time*: the first instant after which the end-effector error stays
  below the band for the rest of the run (:func:`.metrics.tracking_metrics`):
  0 if it never leaves the band, "never" if it is above the band at the end.

The probes (other forgetting factors, sensor noise, an estimator fed the
commanded instead of the applied effort, learning times at finer bands,
error windows around the events, the estimators' prediction errors) never
change a verdict; they are there to explain the ones that differ from the
dissertation. Nothing here tunes a scenario or a controller default.

Output is deterministic: no wall times are written (they are printed), and
the sensor noise of the probe comes from a fixed seed.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from arm_studies.common.tables import markdown_table
from arm_studies.jsonable import finite
from stanford_arm_sim.dh import ARM_JOINTS, STANFORD_DH, joint_names
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import Scenario, load_scenario

from nn_controllers.registry import controller_type
from arm_interfaces.topics import controller_node_name
from arm_runtime.engine import build_controllers, controller_config, run_closed_loop
from arm_graph.experiment import positive_number, run_metrics, with_duration
from arm_graph.sweep import run_many
from arm_graph.sweep_spec import RunSpec
from stanford_arm_sim.metrics import ee_error, tracking_metrics
from arm_graph.plotting import plot_error_panels

PROG = "python -m arm_studies.chapter3"
COMMAND = f"{PROG} --out docs/chapter3 --report docs/chapter3_report.md"

SCENARIOS = ("parabolic", "step", "effective_inertia", "coupling_inertia", "unknown_load", "power_failure")
BASELINE = "computed_torque"
ADAPTIVE = ("mrac1", "mrac2", "mrac3")
CONTROLLERS = (BASELINE, "pid") + ADAPTIVE
BAND = 1e-3  # m: the learning-time band on the end-effector error
LEARNING_BANDS = (1e-3, 5e-4, 2e-4, 1e-4)  # probe: learning time at finer bands
LEARNING_WINDOW = 0.4  # s: the learning signal (0.2 s) and the first 0.2 s of the motion
EVENT_TRANSIENT = 0.3  # s after an event counted as its transient (probe windows)

LABELS = {"computed_torque": "computed torque (10 % H error)", "pid": "PID",
          "mrac1": "control 1 (model 1)", "mrac2": "control 2 (model 2)", "mrac3": "control 3 (model 3)"}
COLORS = {"computed_torque": "black", "pid": "tab:gray", "mrac1": "tab:blue", "mrac2": "tab:orange",
          "mrac3": "tab:green"}
FIGURE = {"parabolic": "3.5", "step": "3.6", "effective_inertia": "3.7", "coupling_inertia": "3.8",
          "unknown_load": "3.9", "power_failure": "3.10"}

# The claims of SEED_NOTES 1.4. The parabolic motion is the text's end-effector parabola (smooth,
# scenarios/parabolic.yaml); step has an acceleration jump at 0.4 s, so for step the dissertation's
# "high-speed smooth motions" (control 2) and "acceleration discontinuities" (control 1) overlap;
# the claims are evaluated as stated: step under (b).
SMOOTH = ("parabolic", "step", "effective_inertia")
DISCONTINUOUS = ("coupling_inertia", "unknown_load", "power_failure")
LEARNING_ORDER = ("mrac1", "mrac3", "mrac2")  # claimed: longest learning time first

# Claim (d) as the text measures it (Sec. 3.3.3: "a learning signal is applied during the first
# 0.2 sec. to enable the adaptation algorithm to converge ... This also permits a relative
# evaluation of the convergence rates"). Defined before any number was looked at
# (docs/decisions.md, "Learning time of claim (d)"): per joint, P = the peak |a-priori prediction
# error| over samples 1..CONVERGENCE_START (the estimator's first errors from theta(0)); the joint
# has converged at the first sample of the learning signal from which |eps| stays at or below
# CONVERGENCE_FRACTION * P up to the end of the learning signal; the run's convergence time is
# that of its slowest joint, None ("not within the learning signal") if a joint never gets there.
CONVERGENCE_FRACTION = 0.1
CONVERGENCE_START = 5   # samples: the first 50 ms at T = 0.01 s

CLAIM_TEXT = {
    "a": "All adaptive controls beat computed torque in every motion.",
    "b": "Control 2 is best for high-speed smooth motions (parabolic, step, effective inertia).",
    "c": "Control 1 is best with rapidly varying coupling inertia, power failure and an unknown load.",
    "d": "Learning time: control 1 > control 3 > control 2.",
}

CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED = "confirmed", "partly confirmed", "not confirmed", "not evaluated"


# -- scenario timing --------------------------------------------------------
def event_time(scenario: Scenario) -> float | None:
    """The first event of the motion (grasp, power failure, or the instant a
    ``step`` segment jumps), in seconds; None for a motion without one."""
    times = [float(ev["time"]) for ev in scenario.events_spec]
    t0 = scenario.preamble
    for seg in scenario.segments:
        if seg["type"] == "step":
            times.append(t0 + float(seg["args"].get("at", 0.0)))
        t0 += seg["duration"]
    times = [t for t in times if t <= scenario.duration]
    return min(times) if times else None


def zoom_interval(scenario: Scenario) -> tuple[float, float, str]:
    """(t0, t1, what) of the magnified panel: the transient after the event if
    the motion has one (from 50 ms before to 450 ms after), else the learning
    phase, the first :data:`LEARNING_WINDOW` seconds."""
    te = event_time(scenario)
    if te is None:
        t1 = min(LEARNING_WINDOW, scenario.duration)
        return 0.0, t1, f"learning: the first {t1:g} s (0.2 s learning signal, then the start of the motion)"
    kind = scenario.events_spec[0]["type"].replace("_", " ") if scenario.events_spec else "step"
    t0, t1 = max(0.0, te - 0.05), min(scenario.duration, te + 0.45)
    return t0, t1, f"transient after the {kind} at {te:g} s ({t0:g}-{t1:g} s)"


# -- runs -------------------------------------------------------------------
class _Proxy:
    """A controller seen through a wrapper: same joints, reset passed on; the
    engine only uses ``joints``, ``reset`` and ``step``."""

    def __init__(self, inner):
        self.inner = inner
        self.joints = inner.joints
        self.centralized = getattr(inner, "centralized", False)

    def reset(self, obs):
        self.inner.reset(obs)

    def step(self, obs):
        return self.inner.step(obs)


class _Recorder(_Proxy):
    """Pass-through that keeps the MRAC's a-priori prediction error per step
    (the trajectory is bit-identical to an unwrapped run)."""

    def __init__(self, inner):
        super().__init__(inner)
        self.prediction_error = []

    def step(self, obs):
        out = self.inner.step(obs)
        self.prediction_error.append(float(out.diagnostics.get("prediction_error", math.nan)))
        return out


class _SensorNoise:
    """Gaussian noise on the measured positions (sigma) and velocities
    (sqrt(2) sigma / T, a backward difference of the noisy position), the same
    draw for every controller at a sample, from a fixed seed."""

    def __init__(self, sigma: float, period: float, seed: int = 0):
        self.sigma, self.sigma_v = sigma, math.sqrt(2.0) * sigma / period
        self.rng = np.random.default_rng(seed)
        self.k, self.draw = None, None

    def __call__(self, obs):
        if obs.k != self.k:
            n = len(obs.position)
            self.k = obs.k
            self.draw = (self.rng.normal(0.0, self.sigma, n), self.rng.normal(0.0, self.sigma_v, n))
        return dataclasses.replace(obs, position=obs.position + self.draw[0], velocity=obs.velocity + self.draw[1])


class _Noisy(_Proxy):
    def __init__(self, inner, noise: _SensorNoise):
        super().__init__(inner)
        self.noise = noise

    def step(self, obs):
        return self.inner.step(self.noise(obs))


@dataclass(frozen=True)
class Probe:
    """A variation for the probes: MRAC parameter ``overrides`` and/or the plant's sensor
    ``noise`` (sigma)."""

    key: str
    label: str
    overrides: dict = field(default_factory=dict)
    noise: float = 0.0

    @property
    def touches_baselines(self) -> bool:
        return bool(self.noise)




# MRAC parameters on the DC motor plant, where u is an armature voltage: the torque-plant values
# scaled by the motors' torque per volt at standstill (gain = N K_t / R_m = 5 N m/V, 10 N/V;
# docs/decisions.md, "DC motor model of the plant"): b0_initial = T gain / 5 kg m^2, b0_min =
# T gain / 20 kg m^2, the 2 N m dither as 0.4 V, the drive rating the amplifier's 40 V.
MOTOR_MRAC = {"b0_initial": 0.01, "b0_min": 2.5e-3, "learning_amplitude": 0.4, "effort_limit": 40.0}


@dataclass(frozen=True)
class Reading:
    """One reading of the text the claims are evaluated under: what the MRAC estimators are
    told the input was (``estimator_input`` of :class:`nn_controllers.mrac.MracConfig`) and what
    drives the joints (``actuator`` of :class:`stanford_arm_sim.plant.PlantConfig`: ``dc_motor``,
    the armature voltages of (2.32)-(2.33), or ``torque``)."""

    key: str
    label: str
    estimator_input: str = "commanded"
    actuator: str = "dc_motor"

    @property
    def overrides(self) -> dict:
        extra = MOTOR_MRAC if self.actuator == "dc_motor" else {}
        return dict(extra, estimator_input=self.estimator_input)

    def touches(self, controller: str) -> bool:
        """Whether ``controller``'s runs differ under this reading from the text's."""
        if self.actuator != READINGS[0].actuator:
            return True
        return controller in ADAPTIVE and self.estimator_input != READINGS[0].estimator_input


# The first is the text's reading (the verdicts, figures, Table 3.1 and probes): DC motors driven
# by armature voltages (Sec. 3.3.1: "the control section calculates the armature voltages"), the
# estimators not told of a power failure. The others are reported beside it.
READINGS = (
    Reading("text", "text's reading: DC motors, estimators see the commanded input", "commanded", "dc_motor"),
    Reading("motor_applied", "DC motors, estimators see the applied input", "applied", "dc_motor"),
    Reading("torque_commanded", "torque-driven plant, commanded input", "commanded", "torque"),
    Reading("torque_applied", "torque-driven plant, applied input (the earlier implementation)", "applied",
            "torque"),
)


class _VoltageDrive(_Proxy):
    """A torque-commanding controller (computed torque, PID) on the DC motor plant: its torque is
    turned into the armature voltage that gives it at the measured velocity, by the motors'
    nominal model (:meth:`stanford_arm_sim.motor.DcMotors.voltage_for_torque`): an amplifier
    with back-e.m.f. compensation. The MRAC needs none: it learns the voltage-to-velocity model."""

    def __init__(self, inner, motors):
        super().__init__(inner)
        idx = list(inner.joints)
        self.gain, self.damping, self.idx = motors.gain[idx], motors.damping[idx], idx

    def step(self, obs):
        out = self.inner.step(obs)
        volts = (np.asarray(out.effort, dtype=float) + self.damping * obs.velocity[self.idx]) / self.gain
        return dataclasses.replace(out, effort=volts)


def default_forgetting() -> float:
    """The bundled MRAC forgetting factor (joint 1), for the texts."""
    return controller_config("mrac1", controller_node_name(ARM_JOINTS[0])).forgetting


# The forgetting-factor and noise probes run on the torque-driven plant with the commanded input
# (the setting the sweep runner, arm_graph.sweep, reproduces) and are compared with that reading's
# runs, not with the text's reading's.
PROBE_READING = "torque_commanded"
DEFAULT_LABEL = "defaults (no noise; torque-driven plant, commanded input)"
PROBES = (
    Probe("forgetting_0.90", "RLS forgetting factor lambda = 0.90", {"forgetting": 0.90}),
    Probe("forgetting_0.95", "lambda = 0.95", {"forgetting": 0.95}),
    Probe("forgetting_0.995", "lambda = 0.995", {"forgetting": 0.995}),
    Probe("noise_0.1", "sensor noise 0.1 mrad / 0.1 mm (velocity 14 mrad/s), seed 0", noise=1e-4),
    Probe("noise_1", "sensor noise 1 mrad / 1 mm (velocity 0.14 rad/s), seed 0", noise=1e-3),
)


def run(scenario: Scenario, controller: str, plant: PlantConfig, probe: Probe | None = None,
        record: bool = False, reading: Reading | None = None):
    """One closed-loop run under ``reading`` (None: the text's); returns (log, recorders or None)."""
    reading = reading or READINGS[0]
    plant = dataclasses.replace(plant, actuator=reading.actuator)
    overrides = None
    if controller in ADAPTIVE:
        overrides = dict(reading.overrides, **(probe.overrides if probe is not None else {}))
    controllers = build_controllers(controller, joint_names(scenario.joints), plant.control_period,
                                    None, overrides)
    if reading.actuator == "dc_motor" and controller not in ADAPTIVE:
        controllers = [_VoltageDrive(c, plant.motors) for c in controllers]
    if probe is not None and probe.noise:
        noise = _SensorNoise(probe.noise, plant.control_period, seed=0)
        controllers = [_Noisy(c, noise) for c in controllers]
    recorders = None
    if record:
        recorders = controllers = [_Recorder(c) for c in controllers]
    log = run_closed_loop(scenario, controllers, plant)
    return log, recorders


def probe_runs(probe: Probe, scenarios, controllers, plant: PlantConfig, band: float) -> list[RunSpec]:
    """The runs of a forgetting or noise probe as sweep runs (:mod:`arm_graph.sweep`): the
    overrides as controller parameters of the adaptive laws, the noise as the plant's sensor
    noise (sigma, velocity sqrt(2) sigma / T, seed 0: the draws of :class:`_SensorNoise`)."""
    settings = {"control_period": plant.control_period, "integration_step": plant.integration_step}
    if probe.noise:
        settings.update(sensor_noise=probe.noise, noise_seed=0)
    return [RunSpec(scenario=s.source or s.name, controller=c, duration=s.duration, band=band,
                    params=tuple(sorted((probe.overrides if c in ADAPTIVE else {}).items())),
                    plant=tuple(sorted(settings.items())))
            for s in scenarios for c in controllers]


def probe_metrics(probe: Probe, scenarios, controllers, plant: PlantConfig, band: float, done=None) -> list[dict]:
    """:func:`clean_metrics` of every scenario x controller run of ``probe``, in that order,
    run by the sweep runner (serially)."""
    results = run_many(probe_runs(probe, scenarios, controllers, plant, band), serial=True,
                       on_result=None if done is None else lambda i, r: done())
    for r in results:
        if r.metrics is None:
            raise RuntimeError(f"probe {probe.key}: {r.error}")
    return [r.metrics for r in results]


def clean_metrics(log, scenario: str, controller: str, band: float) -> dict:
    """:func:`.experiment.run_metrics` without the wall time (the files must be reproducible)."""
    m = run_metrics(log, scenario, controller, band)
    m.pop("wall_time", None)
    return m


# -- claims -------------------------------------------------------------------
def index(metrics) -> dict:
    """{(scenario, controller): metrics} from a list of metric dicts."""
    return {(m["scenario"], m["controller"]): m for m in metrics}


def score(m: dict, key: str = "rms_ee_error") -> float:
    """``m[key]``; +inf for a run that did not finish (it counts as the worst)."""
    return float(m[key]) if m.get("status", FINISHED) == FINISHED else math.inf


def _scenarios(by: dict) -> list[str]:
    return list(dict.fromkeys(s for s, _ in by))


def _controllers(by: dict) -> list[str]:
    return list(dict.fromkeys(c for _, c in by))


def verdict(cases: list[dict]) -> str:
    """confirmed if every case holds, partly if some do, not confirmed if none; not evaluated without cases."""
    if not cases:
        return NOT_EVALUATED
    held = sum(c["holds"] for c in cases)
    return CONFIRMED if held == len(cases) else PARTLY if held else NOT_CONFIRMED


def _claim(key: str, cases: list[dict], note: str = "") -> dict:
    return {"claim": key, "statement": CLAIM_TEXT[key], "verdict": verdict(cases),
            "holds": sum(c["holds"] for c in cases), "cases": len(cases), "details": cases, "note": note}


def _mm(x: float) -> str:
    return "did not finish" if not math.isfinite(x) else f"{1e3 * x:.3f}"


def claim_a(by: dict) -> dict:
    """(a): in every scenario, every adaptive control has a lower RMS end-effector error than computed torque."""
    cases = []
    for s in _scenarios(by):
        if (s, BASELINE) not in by:
            continue
        base = score(by[(s, BASELINE)])
        for c in ADAPTIVE:
            if (s, c) not in by:
                continue
            rms, mx = score(by[(s, c)]), score(by[(s, c)], "max_ee_error")
            cases.append({"scenario": s, "controller": c, "holds": rms < base,
                          "rms_ee_error": rms, "baseline_rms_ee_error": base,
                          "max_ee_error": mx, "baseline_max_ee_error": score(by[(s, BASELINE)], "max_ee_error"),
                          "ratio": rms / base if base > 0 and math.isfinite(base) else None})
    return _claim("a", cases)


def best(by: dict, scenario: str, key: str = "rms_ee_error") -> tuple[str, float]:
    """The controller with the lowest ``key`` in ``scenario`` (ties: the first in run order)."""
    runs = [(c, score(m, key)) for (s, c), m in by.items() if s == scenario]
    return min(runs, key=lambda r: r[1])


def claim_best(key: str, by: dict, winner: str, scenarios) -> dict:
    """``winner`` has the lowest RMS end-effector error of all controllers run, in each of ``scenarios``."""
    cases = []
    for s in scenarios:
        if (s, winner) not in by:
            continue
        name, value = best(by, s)
        by_max = best(by, s, "max_ee_error")[0]
        cases.append({"scenario": s, "holds": name == winner, "best": name, "best_rms_ee_error": value,
                      "winner_rms_ee_error": score(by[(s, winner)]), "best_by_max": by_max,
                      "rms_ee_error": {c: score(m) for (s2, c), m in by.items() if s2 == s},
                      "max_ee_error": {c: score(m, "max_ee_error") for (s2, c), m in by.items() if s2 == s}})
    return _claim(key, cases)


def claim_b(by: dict) -> dict:
    return claim_best("b", by, "mrac2", SMOOTH)


def claim_c(by: dict) -> dict:
    return claim_best("c", by, "mrac1", DISCONTINUOUS)


def _lt(m: dict, key: str = "learning_time") -> float:
    """Learning (convergence) time, +inf for "never" or a run that did not finish."""
    lt = m.get(key)
    return math.inf if lt is None or m.get("status", FINISHED) != FINISHED else float(lt)


def claim_d(by: dict, key: str = "convergence_time") -> dict:
    """(d): in each scenario, learning time of control 1 > control 3 > control 2 (strictly; "never" is
    longest). ``key``: ``convergence_time`` (the text's: convergence within the learning signal,
    :func:`convergence_time`) or ``learning_time`` (settling after events: the last exit from the band)."""
    cases = []
    for s in _scenarios(by):
        if not all((s, c) in by and key in by[(s, c)] for c in LEARNING_ORDER):
            continue
        lts = [_lt(by[(s, c)], key) for c in LEARNING_ORDER]
        holds = all(a > b for a, b in zip(lts, lts[1:]))
        tie = len(set(lts)) == 1
        cases.append({"scenario": s, "holds": holds, "tie": tie,
                      "learning_time": {c: (None if math.isinf(v) else v) for c, v in zip(LEARNING_ORDER, lts)},
                      "band": by[(s, LEARNING_ORDER[0])].get("learning_band"), "key": key})
    ties = sum(c["tie"] for c in cases)
    note = f"{ties} of {len(cases)} motions: all three learning times equal" if ties else ""
    return _claim("d", cases, note)


CLAIMS = {"a": claim_a, "b": claim_b, "c": claim_c, "d": claim_d}


def evaluate_claims(metrics) -> list[dict]:
    """Every claim's verdict and evidence, computed from a list of metric dicts."""
    by = index(metrics)
    return [fn(by) for fn in CLAIMS.values()]


def settling_claim(metrics) -> dict:
    """(d) measured by the band metric instead: settling after events (an alternative, not the text's)."""
    return claim_d(index(metrics), "learning_time")


def convergence_time(recorders, period: float, window: float,
                     fraction: float = CONVERGENCE_FRACTION, start: int = CONVERGENCE_START) -> float | None:
    """The convergence time of claim (d) (see :data:`CONVERGENCE_FRACTION`) from the recorded
    a-priori prediction errors of every joint, within the learning signal [0, ``window``)."""
    n = int(round(window / period))
    times = []
    for r in recorders:
        eps = np.abs(np.asarray(r.prediction_error[:n], dtype=float))
        if len(eps) <= start or not np.isfinite(eps).all():
            return None
        peak = float(eps[1:start + 1].max())
        if peak == 0.0:
            times.append(0.0)
            continue
        above = np.nonzero(eps > fraction * peak)[0]
        k = int(above[-1]) + 1 if len(above) else 0
        if k >= n:
            return None
        times.append(k * period)
    return max(times) if times else None


# -- probes --------------------------------------------------------------------
def learning_times(log, bands) -> dict:
    """{band in mm (str): learning time or None} of one log."""
    return {f"{1e3 * b:g}": tracking_metrics(log.t, log.position, log.ref_position, band=b)["learning_time"]
            for b in bands}


def _window_rms(log, t0: float, t1: float) -> float | None:
    e = ee_error(log.position, log.ref_position)
    mask = (log.t >= t0 - 1e-9) & (log.t < t1 - 1e-9) & np.isfinite(e)
    return float(np.sqrt(np.mean(e[mask] ** 2))) if mask.any() else None


def event_windows(log, scenario: Scenario) -> dict | None:
    """RMS end-effector error before the event, over its transient and after."""
    te = event_time(scenario)
    if te is None:
        return None
    t_end = scenario.duration + 1e-6
    return {"event_time": te,
            "before": _window_rms(log, 0.0, te),
            "transient": _window_rms(log, te, te + EVENT_TRANSIENT),
            "after": _window_rms(log, te + EVENT_TRANSIENT, t_end)}


ESTIMATOR_WINDOWS = ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.4))


def estimator_windows(recorders, period: float) -> dict:
    """Peak over joints of |a-priori prediction error| (rad/s or m/s) in each
    of :data:`ESTIMATOR_WINDOWS`, from the recorded MRAC diagnostics."""
    eps = np.abs(np.array([r.prediction_error for r in recorders], dtype=float)).T
    t = np.arange(len(eps)) * period
    out = {}
    for a, b in ESTIMATOR_WINDOWS:
        mask = (t >= a - 1e-9) & (t < b - 1e-9)
        out[f"{a:g}-{b:g}"] = float(np.nanmax(eps[mask])) if mask.any() else None
    return out


def compact(m: dict) -> dict:
    """The part of a run's metrics the claim evaluators use."""
    return {k: m[k] for k in ("scenario", "controller", "status", "rms_ee_error", "max_ee_error",
                              "learning_time", "learning_band", "convergence_time") if k in m}


# -- tables ------------------------------------------------------------------------
_KIND = {link.name: link.kind for link in STANFORD_DH}


def joint_unit(joint: str) -> str:
    """Unit of a joint's error in the table: mm for the prismatic joint, mrad otherwise."""
    return "mm" if _KIND.get(joint) == "prismatic" else "mrad"


def _num(x) -> str:
    return f"{1e3 * x:.3f}"


def _learning(m: dict) -> str:
    return "never" if m["learning_time"] is None else f"{m['learning_time']:.2f}"


def _convergence_cell(m: dict) -> str:
    if "convergence_time" not in m:
        return "-"
    return "not within" if m["convergence_time"] is None else f"{m['convergence_time']:.2f}"


def table_markdown(metrics: list[dict]) -> str:
    """Table 3.1 reproduced: one line per run. Errors in mm (end effector,
    prismatic joint) or mrad (revolute joints), 3 decimals; learning time in s."""
    joints = metrics[0]["joint_names"] if metrics else []
    band = metrics[0]["learning_band"] if metrics else BAND
    units = [joint_unit(j) for j in joints]
    header = (["scenario", "controller", "RMS ee (mm)", "max ee (mm)"]
              + [f"RMS {j} ({u})" for j, u in zip(joints, units)]
              + [f"max {j} ({u})" for j, u in zip(joints, units)]
              + ["convergence time (s)", f"settling after events, {1e3 * band:g} mm (s)", "saturated samples",
                 "status"])
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for m in metrics:
        status = m["status"] if m["status"] == FINISHED else f"{m['status']}: {m['message']}"
        cells = ([m["scenario"], m["controller"], _num(m["rms_ee_error"]), _num(m["max_ee_error"])]
                 + [_num(v) for v in m["rms_joint_error"]] + [_num(v) for v in m["max_joint_error"]]
                 + [_convergence_cell(m), _learning(m), ", ".join(str(s) for s in m["saturations"]), status])
        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def table_page(metrics: list[dict], band: float) -> str:
    return (f"# Table 3.1 reproduced: Chapter 3 motions x controllers\n\n"
            f"Generated by `{COMMAND}`; do not edit. RMS and max over every sample of the run "
            f"(the 0.2 s learning signal included). ee: end-effector error |p(y_d) - p(y)|. "
            f"Convergence time (adaptive controls): the slowest joint's |a-priori prediction error| "
            f"falls to and stays at or below {100 * CONVERGENCE_FRACTION:g} % of its start-up peak within the "
            f"0.2 s learning signal (not within: it does not). Settling after events: first instant after which "
            f"the end-effector error stays below {1e3 * band:g} mm (0: never above it; never: above it at the end). Saturated samples: "
            f"samples whose command exceeded the joint's effort limit, per joint.\n\n"
            + table_markdown(metrics))


def _md_table(header: list[str], rows: list[list]) -> str:
    return markdown_table(header, rows) + "\n"


# -- report ----------------------------------------------------------------------
def _pct(a: float, b: float) -> str:
    """How much larger a is than b, in percent."""
    return f"{100 * (a / b - 1):.0f} %" if b > 0 and math.isfinite(a) and math.isfinite(b) else "n/a"


def _short(c: str) -> str:
    return {"mrac1": "control 1", "mrac2": "control 2", "mrac3": "control 3",
            "computed_torque": "computed torque", "pid": "PID"}.get(c, c)


def _evidence(claim: dict) -> str:
    """One line of numbers for the summary table."""
    key, details = claim["claim"], claim["details"]
    if not details:
        return "no run of the motions and controllers it needs"
    if key == "a":
        worst = max(details, key=lambda d: d["ratio"] if d["ratio"] is not None else math.inf)
        fails = [f"{d['controller']} on {d['scenario']}" for d in details if not d["holds"]]
        ratio = "n/a" if worst["ratio"] is None else f"{worst['ratio']:.3f}"
        text = (f"{claim['holds']}/{claim['cases']} (motion, control) pairs; worst ratio adaptive/computed "
                f"torque {ratio} ({_short(worst['controller'])}, {worst['scenario']})")
        return text + (f"; fails: {', '.join(fails)}" if fails else "")
    if key in ("b", "c"):
        return "; ".join(f"{d['scenario']}: best {_short(d['best'])} {_mm(d['best_rms_ee_error'])} mm"
                         + ("" if d["holds"] else f" vs {_mm(d['winner_rms_ee_error'])} mm") for d in details)
    if key == "d":
        def fmt(v):
            return ("never" if details[0].get("key") == "learning_time" else "not within") if v is None \
                else f"{v:.2f}"
        return "; ".join(f"{d['scenario']}: " + " / ".join(fmt(d["learning_time"][c]) for c in LEARNING_ORDER)
                         for d in details) + " s (controls 1 / 3 / 2)"
    return ""


def _claim_section(claim: dict, explanation: str) -> str:
    key, details = claim["claim"], claim["details"]
    out = [f"### ({key}) {claim['statement']}\n",
           f"**Verdict: {claim['verdict']}** ({claim['holds']} of {claim['cases']} cases hold"
           + (f"; {claim['note']}" if claim["note"] else "") + ").\n"]
    if key == "a":
        rows = {}
        for d in details:
            row = rows.setdefault(d["scenario"], [d["scenario"], f"{_mm(d['baseline_rms_ee_error'])} "
                                                  f"({_mm(d['baseline_max_ee_error'])})"])
            row.append(f"{_mm(d['rms_ee_error'])} ({_mm(d['max_ee_error'])})" + ("" if d["holds"] else " **no**"))
        present = [c for c in ADAPTIVE if any(d["controller"] == c for d in details)]
        header = ["motion", "computed torque"] + [_short(c) for c in present]
        out.append("RMS (max) end-effector error, mm; **no** marks a control that does not beat computed torque.\n")
        out.append(_md_table(header, list(rows.values())))
    elif key in ("b", "c"):
        controllers = list(dict.fromkeys(c for d in details for c in d["rms_ee_error"]))
        header = ["motion"] + [_short(c) for c in controllers] + ["best (RMS)", "best (max)", "holds"]
        rows = [[d["scenario"]] + [f"{_mm(d['rms_ee_error'][c])} ({_mm(d['max_ee_error'][c])})" for c in controllers]
                + [_short(d["best"]), _short(d["best_by_max"]), "yes" if d["holds"] else "**no**"] for d in details]
        out.append("RMS (max) end-effector error, mm. Best = lowest RMS; the max is shown for comparison.\n")
        out.append(_md_table(header, rows))
    elif key == "d":
        header = ["motion"] + [f"{_short(c)} (s)" for c in LEARNING_ORDER] + ["1 > 3 > 2"]
        never = "never" if details and details[0].get("key") == "learning_time" else "not within"
        rows = [[d["scenario"]] + [never if d["learning_time"][c] is None else f"{d['learning_time'][c]:.2f}"
                                   for c in LEARNING_ORDER]
                + ["yes" if d["holds"] else ("tie" if d["tie"] else "**no**")] for d in details]
        band = details[0]["band"] if details else BAND
        if details and details[0].get("key", "convergence_time") == "convergence_time":
            out.append(f"Convergence time within the learning signal (s; the slowest joint's; *not within* "
                       f"0.2 s counts as the longest): |eps| stays at or below "
                       f"{100 * CONVERGENCE_FRACTION:g} % of its start-up peak.\n")
        else:
            out.append(f"Settling after events: the last exit from the {1e3 * band:g} mm band.\n")
        out.append(_md_table(header, rows))
    if explanation and claim["verdict"] != CONFIRMED:
        out.append(f"**Why it differs** (interpretation; the numbers are measured):\n\n{explanation}\n")
    return "\n".join(out)


def _best_under(probe: dict, scenario: str) -> str:
    by = index(probe["runs"])
    return best(by, scenario)[0] if any(s == scenario for s, _ in by) else "-"


def explain_a(claims, probes, by) -> str:
    claim = claims["a"]
    fails = [d for d in claim["details"] if not d["holds"]]
    lines = [f"- {_short(d['controller'])} on {d['scenario']}: {_mm(d['rms_ee_error'])} mm against "
             f"{_mm(d['baseline_rms_ee_error'])} mm for computed torque." for d in fails]
    return ("\n".join(lines) + "\n\nComputed torque here has the exact f + g along the reference and a 10 % "
            "inertia error only; a run where it wins is one where that model error is too small to matter.")


def _convergence(conv: dict) -> tuple[str, str, bool]:
    """(the medians as text, the window in which each control's peak prediction
    error first falls below 10 % of its start-up value, whether every control
    got there within the 0.2 s learning signal)."""
    windows = list(conv[next(iter(conv))])
    values = "; ".join(f"{_short(c)} " + " / ".join("-" if v is None else f"{v:.1e}" for v in conv[c].values())
                       for c in conv)
    values = f"in the windows {', '.join(w + ' s' for w in windows)}: {values}"
    settle, early = [], True
    for c, w in conv.items():
        first = next(iter(w.values()))
        hit = next((k for k, v in w.items() if v is not None and first and v < 0.1 * first), None)
        settle.append(f"{_short(c)} {hit + ' s' if hit else 'not within 0.4 s'}")
        early = early and hit is not None and float(hit.split("-")[1]) <= 0.2 + 1e-9
    return values, "; ".join(settle), early


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _change(new: float, old: float) -> str:
    return f"{100 * (new / old - 1):+.0f} %" if old > 0 and math.isfinite(new) and math.isfinite(old) else "n/a"


def explain_b(claims, probes, by) -> str:
    claim = claims["b"]
    fails = [d for d in claim["details"] if not d["holds"]]
    if not fails:
        return ""
    lam = default_forgetting()
    gaps = ", ".join(f"{d['scenario']} {_mm(d['winner_rms_ee_error'])} mm against {_short(d['best'])}'s "
                     f"{_mm(d['best_rms_ee_error'])} mm (+{_pct(d['winner_rms_ee_error'], d['best_rms_ee_error'])})"
                     for d in fails)
    paras = [f"Control 2 is not the best where the dissertation says it is: {gaps}. A reading: model 2 lumps "
             "gravity, the coupling torques and the change of the effective inertia into one constant V_i that "
             f"RLS can follow only by forgetting; with lambda = {lam:g} the estimator remembers about "
             f"1/(1 - lambda) = {1 / (1 - lam):.0f} samples, as long as the fast parts of these motions, so V^_i lags. "
             "Model 1 writes gravity and coupling as (locally linear) functions of the joint positions, so its "
             "parameters change slowly along a smooth motion and it predicts what model 2 has to chase."]
    conv = probes.get("estimator_convergence", {})
    if conv:
        values, settle, early = _convergence(conv)
        paras.append("The dissertation credits control 2 with the fastest convergence. Here the peak a-priori "
                     f"prediction error (median over the motions) falls below 10 % of its start-up value within "
                     f"{settle} ({values}; rad/s, m/s for joint_3)"
                     + (": every estimator has converged before the motion starts at 0.2 s, so fewer parameters "
                        "buy no head start and what remains is the structure of the models." if early else "."))
    settings = probes.get("settings", {})
    default = index(probes.get("default_runs", []))
    sweep = []
    for key in ("forgetting_0.90", "forgetting_0.95", "forgetting_0.995"):
        if key not in settings:
            continue
        p = settings[key]
        c = next(x for x in p["claims"] if x["claim"] == "b")
        pb = index(p["runs"])
        elsewhere = ", ".join(f"{d['scenario']} {_short(d['best'])}" for d in c["details"] if not d["holds"])
        changes2 = [_change(score(pb[(d['scenario'], 'mrac2')]), score(default[(d['scenario'], 'mrac2')]))
                    for d in c["details"] if (d["scenario"], "mrac2") in default]
        changes1 = [_change(score(pb[(d['scenario'], 'mrac1')]), score(default[(d['scenario'], 'mrac1')]))
                    for d in c["details"] if (d["scenario"], "mrac1") in default]
        sweep.append(f"{p['label']}: control 2 best in {c['holds']} of {c['cases']}"
                     + (f" (elsewhere {elsewhere})" if elsewhere else "")
                     + f"; RMS change against lambda = {lam:g}, control 2 {', '.join(changes2)}, "
                       f"control 1 {', '.join(changes1)}")
    if sweep:
        scen = ", ".join(d["scenario"] for d in claim["details"])
        text = (f"Forgetting-factor probe (on the torque-driven plant with the commanded input; changes listed for "
                f"{scen}): " + "; ".join(sweep) + ".")
        short = settings.get("forgetting_0.90")
        if short is not None:
            pb = index(short["runs"])
            rel = {c: np.mean([score(pb[(d['scenario'], c)]) / score(default[(d['scenario'], c)])
                               for d in claim["details"] if (d['scenario'], c) in default])
                   for c in ("mrac1", "mrac2")}
            if rel["mrac2"] < rel["mrac1"]:
                text += (" A shorter memory helps control 2 more than control 1, which supports the "
                         "reading that control 2's error is the lag of V^_i; but even then control 2 is not "
                         "consistently the best.")
            else:
                text += (" A shorter memory does not help control 2 more than control 1, which does not "
                         "support that reading.")
        paras.append(text)
    noise = []
    for key in ("noise_0.1", "noise_1"):
        if key in settings:
            c = next(x for x in settings[key]["claims"] if x["claim"] == "b")
            wins = [d["scenario"] for d in c["details"] if d["holds"]]
            noise.append(f"{settings[key]['label']}: control 2 best in {c['holds']} of {c['cases']}"
                         + (f" ({', '.join(wins)})" if wins else ""))
    if noise:
        paras.append("Sensor noise (expected to favour the model with the fewest parameters; torque-driven plant, "
                     "commanded input): " + "; ".join(noise) + ".")
    paras.append(f"The scan's lambda = {lam:g}, the scenarios and the controller defaults were kept; the claim is "
                 "reported as measured.")
    return "\n\n".join(paras)


def explain_c(claims, probes, by) -> str:
    claim = claims["c"]
    fails = [d for d in claim["details"] if not d["holds"]]
    if not fails:
        return ""
    out = []
    windows = probes.get("event_windows", {})
    for d in fails:
        s = d["scenario"]
        text = (f"On {s} {_short(d['best'])} has the lowest RMS error ({_mm(d['best_rms_ee_error'])} mm), "
                f"control 1 {_mm(d['winner_rms_ee_error'])} mm "
                f"(+{_pct(d['winner_rms_ee_error'], d['best_rms_ee_error'])}).")
        w = windows.get(s)
        if w:
            te = next(iter(w.values()))["event_time"]
            parts = "; ".join(f"{_short(c)} {_mm(v['before'] or 0)} / {_mm(v['transient'] or 0)} / "
                              f"{_mm(v['after'] or 0)}" for c, v in w.items())
            best_after = min(w, key=lambda c: w[c]["after"] if w[c]["after"] is not None else math.inf)
            best_trans = min(w, key=lambda c: w[c]["transient"] if w[c]["transient"] is not None else math.inf)
            text += (f" Split at the event ({te:g} s) into before / the {EVENT_TRANSIENT:g} s after it / the rest "
                     f"(RMS, mm): {parts}. {_cap(_short(best_trans))} is best over the transient, which dominates "
                     f"the RMS, and {_short(best_after)} after it.")
            if s == "power_failure" and best_trans != "mrac1":
                text += (" During the 40 ms failure no control acts, so the error grows alike for all three; "
                         "the recovery is then set mostly by the position loop (3.1), c = 34 1/s, common to "
                         "them, and model 1's extra parameters do not shorten it.")
        for r in list(probes.get("readings", {}).values())[1:]:
            pb = index(r["runs"])
            if all((s, c) in pb for c in ADAPTIVE):
                nums = ", ".join(f"{_short(c)} {_mm(score(pb[(s, c)]))}" for c in ADAPTIVE)
                text += f" Under the other reading ({r['label']}) the RMS errors on {s} are {nums} mm, " \
                        f"best {_short(best(pb, s)[0])}."
        out.append(text)
    return "\n\n".join(out)


def _first_to_settle(case: dict) -> str | None:
    """The control with the strictly shortest learning time in a claim-(d) case (None if none is)."""
    times = {c: math.inf if v is None else v for c, v in case["learning_time"].items()}
    first = min(times, key=times.get)
    return first if math.isfinite(times[first]) and sum(v == times[first] for v in times.values()) == 1 else None


def _times(d: dict, never: str = "not within") -> str:
    return " / ".join(never if d["learning_time"][c] is None else f"{d['learning_time'][c]:.2f}"
                      for c in LEARNING_ORDER)


def _median_time(ms: list[dict], controller: str) -> str:
    v = [math.inf if m.get("convergence_time") is None else m["convergence_time"]
         for m in ms if m["controller"] == controller]
    if not v:
        return "-"
    med = float(np.median(v))
    return "not within 0.2 s" if not math.isfinite(med) else f"{med:.2f} s"


def explain_d(claims, probes, by) -> str:
    """Why (d), measured as the text measures it (convergence within the learning signal), fails."""
    claim = claims["d"]
    lines = []
    ties = [d for d in claim["details"] if d["tie"]]
    others = [d for d in claim["details"] if not d["tie"] and not d["holds"]]
    if ties:
        lines.append("All three controls converge at the same sample on "
                     + ", ".join(f"{d['scenario']} ({_times(d).split(' / ')[0]} s)" for d in ties) + ".")
    if others:
        lines.append("Where the times differ, the order is not 1 > 3 > 2: "
                     + "; ".join(f"{d['scenario']} {_times(d)}" for d in others) + " s (controls 1 / 3 / 2).")
    def no_later(details):
        both = [d for d in details if None not in (d["learning_time"]["mrac1"], d["learning_time"]["mrac2"])]
        return sum(d["learning_time"]["mrac1"] <= d["learning_time"]["mrac2"] for d in both), len(details)

    n, total = no_later(claim["details"])
    same = sum(d["learning_time"]["mrac1"] == d["learning_time"]["mrac2"] for d in claim["details"])
    lines.append(f"Control 1 (11 parameters) converges no later than control 2 (3 parameters) in {n} of {total} "
                 f"motions (both within the learning signal), at the same sample in {same}."
                 + (" So the number of parameters does not set the convergence here: with noise-free data and "
                    "F(0) = 10000 I, what limits both estimators is the excitation - the learning signal and the "
                    "PRBS dither of the first 0.1 s, which they see alike - and model 1, whose regressors contain "
                    "model 2's, learns as fast." if same == total and total else ""))
    window = probes.get("learning_window", {})
    if window:
        parts = []
        for p in window.values():
            c = p["claim"]
            medians = ", ".join(f"{_short(x)} {_median_time(p['runs'], x)}" for x in LEARNING_ORDER)
            n, total = no_later(c["details"])
            parts.append(f"{p['label']}: (d) {c['verdict']} ({c['holds']} of {c['cases']}); median convergence "
                         f"time {medians}; control 1 no later than control 2 (both within) in {n} of {total}")
        slow = [p["label"] for p in window.values()
                if all(m.get("convergence_time") is None for m in p["runs"])]
        lines.append("Mechanism probe (the learning signal alone, 0-0.2 s, everything else as above; the "
                     "suggested reading: with noise-free data and F(0) = 10000 I the RLS identifies even the "
                     "11 parameters of model 1 within a few samples, and model 1's regressors contain model "
                     "2's, so it learns as fast): " + "; ".join(parts) + "."
                     + (f" Under {', '.join(slow)} no control gets within {100 * CONVERGENCE_FRACTION:g} % of its "
                        "start-up error within the 0.2 s, so at this threshold the probe cannot order them either."
                        if slow else ""))
    return "\n\n".join(lines)


def explain_settling(claim: dict, probes: dict) -> str:
    """Why (d) measured by the band metric (settling after events) fails."""
    lines = []
    ties = [d for d in claim["details"] if d["tie"]]
    others = [d for d in claim["details"] if not d["tie"] and not d["holds"]]
    if ties:
        zero = [d["scenario"] for d in ties if d["learning_time"]["mrac1"] == 0]
        same = [f"{d['scenario']} ({d['learning_time']['mrac1']:.2f} s)" for d in ties
                if d["learning_time"]["mrac1"] not in (0, None)]
        parts = []
        if zero:
            parts.append(f"on {', '.join(zero)} no control ever leaves the band (settling time 0)")
        if same:
            parts.append(f"on {', '.join(same)} all three settle at the same sample after the event")
        lines.append(f"At the {1e3 * BAND:g} mm band settling after events mostly does not separate the controls: "
                     + "; ".join(parts) + ".")
    if others:
        with_event = [d["scenario"] for d in others if d["scenario"] in probes.get("event_windows", {})]
        without = [d["scenario"] for d in others if d["scenario"] not in with_event]
        text = ("Where the times differ, the order is not 1 > 3 > 2: "
                + "; ".join(f"{d['scenario']} " + " / ".join(
                    "never" if d["learning_time"][c] is None else f"{d['learning_time'][c]:.2f}"
                    for c in LEARNING_ORDER) for d in others) + " s (controls 1 / 3 / 2).")
        if with_event:
            text += f" On {', '.join(with_event)} the settling time is the recovery from the event"
            text += (f", and on {', '.join(without)} the end of the last excursion above the band during the "
                     "motion" if without else "")
            text += "; neither measures the convergence of the estimator at the start."
        elif without:
            text += (f" On {', '.join(without)} it is the end of the last excursion above the band during the "
                     "motion, not the convergence of the estimator at the start.")
        lines.append(text)
    lb = probes.get("learning_bands", {})
    if lb:
        counts, fastest_total = [], 0
        for b, c in lb["claims"].items():
            fastest = sum(1 for d in c["details"] if _first_to_settle(d) == "mrac1")
            fastest_total += fastest
            counts.append(f"{b} mm: holds in {c['holds']} of {c['cases']}, control 1 the first to settle in {fastest}")
        text = "At finer bands: " + "; ".join(counts) + "."
        if fastest_total:
            text += (" Where a band separates the controls, control 1 - claimed the slowest - is often the first "
                     "to settle, because its error is the smallest (table above).")
        lines.append(text)
    conv = probes.get("estimator_convergence", {})
    if conv:
        values, settle, early = _convergence(conv)
        text = ("Measured on the estimators directly, the median peak a-priori prediction error falls below "
                f"10 % of its start-up value within {settle} ({values}).")
        if early:
            text += (" With F(0) = 10000 I on normalized parameters, the 0.2 s learning signal and the PRBS "
                     "dither of the first 0.1 s, every model is identified within the learning signal, so the "
                     "ordering by number of parameters (11, 7, 3) has no time to show in the end-effector error "
                     "after it.")
        lines.append(text)
    return "\n\n".join(lines)


EXPLAIN = {"a": explain_a, "b": explain_b, "c": explain_c, "d": explain_d}


def _config_lines(controllers, joints, plant) -> list[str]:
    """Each controller's configuration as its nodes get it (bundled parameter files)."""
    out = []
    names = joint_names(joints)
    for c in controllers:
        cls = controller_type(c)
        nodes = [controller_node_name(None)] if cls.centralized else [controller_node_name(n) for n in names]
        configs = {n: dataclasses.asdict(controller_config(c, n)) for n in nodes}
        distinct = list({json.dumps(v, sort_keys=True): v for v in configs.values()}.values())
        if len(distinct) == 1:
            text = ", ".join(f"{k} = {v}" for k, v in distinct[0].items())
            out.append(f"- `{c}` ({LABELS.get(c, c)}): {text}")
        else:
            per = "; ".join(f"{n}: " + ", ".join(f"{k} = {v}" for k, v in cfg.items()) for n, cfg in configs.items())
            out.append(f"- `{c}` ({LABELS.get(c, c)}): {per}")
    return out


def report_markdown(result: dict, out_dir: Path, report_path: Path) -> str:
    """The report page; figures linked relative to the page."""
    inputs, claims_list, probes = result["inputs"], result["claims"], result["probes"]
    claims = {c["claim"]: c for c in claims_list}
    by = index(result["runs"])
    rel = Path(os.path.relpath(out_dir.resolve(), report_path.resolve().parent)).as_posix()
    band = inputs["band"]
    lines = [
        "# Chapter 3 comparison: decentralized MRAC against computed torque and PID",
        "",
        "Sec. 3.3 - 3.4.1, Figs. 3.5 - 3.10 and Table 3.1 of the dissertation, measured with this "
        "implementation. Generated, not written: the verdicts below are computed from the measured metrics "
        "by `arm_studies/chapter3.py` (`claim_a` ... `claim_d`); rerunning the command regenerates this "
        "page, the table and the metrics identically. Only the \"why it differs\" paragraphs are hand-written "
        "text, with their numbers filled in from the runs.",
        "",
        "Regenerate (from the repository root; a few minutes):",
        "",
        "```",
        COMMAND,
        "```",
        "",
        "The switched control of Sec. 3.4.2 - 3.5 (rule base and NN classifier choosing these controls per "
        "joint on the composite task, Figs. 3.19 - 3.21) is measured on its own page: "
        "[composite_report.md](composite_report.md) (`make composite`).",
        "",
    ]
    if inputs.get("shortened"):
        lines += [f"**This page comes from a shortened configuration:** {inputs['shortened']}.", ""]
    lines += [
        "## Inputs",
        "",
        f"- Motions (`stanford_arm_sim/scenarios/<name>.yaml`): {', '.join(inputs['scenarios'])}.",
        f"- Controllers: {', '.join(inputs['controllers'])}, each from its bundled parameter file "
        "(`nn_controllers/config/`):",
        *[f"  {line}" for line in inputs["controller_config"]],
        f"- Plant: control period T = {inputs['control_period']} s, RK4 step {inputs['integration_step']} s; "
        "in-process engine (`arm_runtime.engine.run_closed_loop`, the loop the ROS graph runs). Under the "
        "text's reading the joints are driven by DC motors (`PlantConfig(actuator=\"dc_motor\")`, "
        "`stanford_arm_sim/motor.py`, assumed constants in docs/decisions.md): the controllers' output is an "
        "armature voltage; the MRAC's parameters then are the bundled ones with "
        + ", ".join(f"{k} = {v:g}" for k, v in MOTOR_MRAC.items())
        + " (the torque values scaled by the motors' 5 N m/V), and computed torque and PID drive the motors "
        "through their nominal inverse model (an amplifier with back-e.m.f. compensation).",
        f"- Learning-time band: {1e3 * band:g} mm on the end-effector error.",
        "",
        "## Definitions",
        "",
        "- End-effector error: |p(y_d) - p(y)|, p the forward kinematics of the three joints; joint error "
        "e_i = y_d,i - y_i. RMS and max over every sample of the run, the 0.2 s learning signal included.",
        "- *Best* in a motion: the lowest RMS end-effector error among the controllers run (the max is shown "
        "beside it); a run that did not finish counts as the worst. *Beats*: a lower RMS end-effector error.",
        "- *Learning time* (claim (d), as the text measures it: \"a learning signal is applied during the first "
        "0.2 sec. to enable the adaptation algorithm to converge ... This also permits a relative evaluation of "
        "the convergence rates\", Sec. 3.3.3): the *convergence time* from the cold start of the run. Per joint, "
        f"P = the peak |a-priori prediction error| eps(k) over samples 1-{CONVERGENCE_START}; the joint has "
        f"converged at the first sample of the learning signal from which |eps| stays at or below "
        f"{100 * CONVERGENCE_FRACTION:g} % of P up to the end of the learning signal (0.2 s); the run's "
        "convergence time is its slowest joint's, *not within* if a joint never gets there. Fixed before any "
        "number was looked at (docs/decisions.md). (d) holds in a motion if the times are strictly ordered "
        "1 > 3 > 2 (*not within* counts as the longest); equal times do not hold.",
        f"- *Settling after events* (the band metric; an alternative reading of (d), not the text's): the first "
        f"instant after which the end-effector error stays below {1e3 * band:g} mm for the rest of the run "
        "(`tracking_metrics(..., band=...)`, key `learning_time`): 0 if it never leaves the band, never if it is "
        "above the band at the end; it is set by the last event of the run.",
        "- *Readings*: " + "; ".join(f"**{r['label']}**" + (" (the verdicts, Table 3.1, the figures and the "
                                                            "probes)" if i == 0 else "")
                                    for i, r in enumerate(result.get("readings", {}).values())) + ". "
        "`estimator_input` of `nn_controllers/mrac.py`: *commanded*, the estimator's input entry is the command "
        "the controller sent (it is not told of a power failure or a saturation); *applied*, the effort the "
        "plant applied (zero during the power failure).",
        "- Verdict: *confirmed* if the claim holds in every case, *partly confirmed* if in some, "
        "*not confirmed* if in none.",
        "- Motions as the text describes them: the parabolic motion is a parabola of the end effector in the "
        "base frame through the closed-form inverse kinematics, smooth, without acceleration jumps (Sec. 3.3.2); "
        "the unknown load is grasped on the effective-inertia trajectory (Sec. 3.3.5). The earlier readings "
        "(a joint-space bang-bang motion, a grasp on a separate quintic) are the bundled scenarios "
        "`parabolic_joint` and `unknown_load_quintic`. Step has an acceleration jump at 0.4 s, so for step the "
        "dissertation's \"high-speed smooth motions\" (control 2) and \"acceleration discontinuities\" "
        "(control 1) overlap. The claims are evaluated as stated: parabolic, step and effective inertia under "
        "(b); coupling inertia, unknown load and power failure under (c).",
        "",
        "## Verdicts",
        "",
        *_verdict_table(result),
        "## The claims in detail",
        "",
    ]
    for c in claims_list:
        explanation = (EXPLAIN[c["claim"]](claims, dict(probes, readings=result.get("readings", {})), by)
                       if c["verdict"] not in (CONFIRMED, NOT_EVALUATED) else "")
        lines += [_claim_section(c, explanation), ""]
        if c["claim"] == "d" and result.get("readings"):
            st = next(iter(result["readings"].values()))["settling"]
            if st["cases"]:
                section = _claim_section(dict(st, statement=SETTLING_STATEMENT),
                                         explain_settling(st, probes) if st["verdict"] != CONFIRMED else "")
                lines += [section.replace("### (d) ", "#### (d, alternative metric) ", 1), ""]
    lines += _readings_section(result)
    lines += ["## Table 3.1 (reproduced)", "",
              f"Also in [`{rel}/table.md`]({rel}/table.md); every run's full metrics in "
              f"[`{rel}/metrics.json`]({rel}/metrics.json). Errors in mm (end effector, prismatic joint_3) or "
              f"mrad (revolute joints); convergence time and settling after events ({1e3 * band:g} mm) in s; saturated "
              f"samples per joint.", "",
              table_markdown(result["runs"]), "## Figures", ""]
    for s in inputs["scenarios"]:
        z = inputs["zoom"][s]
        fig = FIGURE.get(s)
        lines += [f"![{s}]({rel}/{s}.png)", "",
                  f"*{'Fig. ' + fig + ' (analogue), ' if fig else ''}{s}*: end-effector error of the "
                  f"{len(inputs['controllers'])} controllers (log scale, top), magnified over the {z['what']} "
                  f"(middle; shaded on the top panel), and |y_d - y| per joint (bottom). Dashed: the "
                  f"{1e3 * band:g} mm band; red shading: power failure; purple line: grasp.", ""]
    lines += _probe_section(probes, inputs)
    return "\n".join(lines).rstrip() + "\n"


SETTLING_STATEMENT = "Learning time measured as settling after events (1 mm band): control 1 > control 3 > control 2."


def _verdict_table(result: dict) -> list[str]:
    """The verdicts under the text's reading, and beside them under the other readings."""
    readings = list(result.get("readings", {}).values())
    alt = readings[1:]
    header = ["claim", "verdict (text's reading)", "numbers"] + [r["label"] for r in alt]
    rows = []
    for c in result["claims"]:
        rows.append([f"({c['claim']}) {c['statement']}", f"**{c['verdict']}**", _evidence(c)]
                    + [next(x["verdict"] for x in r["claims"] if x["claim"] == c["claim"]) for r in alt])
    if readings:
        st = readings[0]["settling"]
        rows.append([f"(d, alternative metric) {SETTLING_STATEMENT}", st["verdict"], _evidence(st)]
                    + [r["settling"]["verdict"] for r in alt])
    return [_md_table(header, rows)]


def _readings_section(result: dict) -> list[str]:
    """Each claim's numbers under the readings other than the text's."""
    readings = list(result.get("readings", {}).values())
    if len(readings) < 2:
        return []
    lines = ["## The claims under the other readings", "",
             "The same runs, motions and controller parameters, except what the reading changes (runs that "
             "the reading does not change are shared).", ""]
    for r in readings[1:]:
        rows = [[f"({c['claim']})", c["verdict"], _evidence(c)] for c in r["claims"]]
        rows.append(["(d, settling after events)", r["settling"]["verdict"], _evidence(r["settling"])])
        lines += [f"### {_cap(r['label'])}", "", _md_table(["claim", "verdict", "numbers"], rows)]
        first = readings[0]
        by_alt, by_text = index(r["runs"]), index(first["runs"])
        rms = [[s] + [f"{_mm(score(by_text[(s, c)]))} / {_mm(score(by_alt[(s, c)]))}" for c in ADAPTIVE]
               for s in _scenarios(by_alt) if all((s, c) in by_alt and (s, c) in by_text for c in ADAPTIVE)]
        if rms:
            lines += [f"RMS end-effector error (mm), {first['label']} / {r['label']}:", "",
                      _md_table(["motion"] + [_short(c) for c in ADAPTIVE], rms)]
    return lines


def _probe_section(probes: dict, inputs: dict) -> list[str]:
    if not probes:
        return []
    lines = ["## Probes (never used for the verdicts)", "",
             "Extra runs and measures that explain the verdicts; the scenarios and the controller defaults "
             "are those above.", ""]
    settings = probes.get("settings", {})
    if settings:
        scen = inputs["scenarios"]
        rows = [[DEFAULT_LABEL] + [_short(best(index(probes["default_runs"]), s)[0]) for s in scen]
                + [c["verdict"] for c in probes["default_claims"] if c["claim"] in "abc"]]
        for p in settings.values():
            rows.append([p["label"]] + [_short(_best_under(p, s)) for s in scen]
                        + [c["verdict"] for c in p["claims"] if c["claim"] in "abc"])
        lines += ["### Best control (lowest RMS end-effector error) under variations", "",
                  "On the torque-driven plant with the commanded input (the reading the sweep runner reproduces), "
                  "against that reading's runs.", "",
                  "MRAC parameter variations rerun the three controls only (computed torque and PID unchanged); "
                  "the noise probes rerun all five controllers.", "",
                  _md_table(["variation"] + scen + ["(a)", "(b)", "(c)"], rows),
                  "RMS end-effector error (mm) of controls 1 / 2 / 3 under each variation:", ""]
        rows = []
        for label, runs in [(DEFAULT_LABEL, probes["default_runs"])] + \
                [(p["label"], p["runs"]) for p in settings.values()]:
            by = index(runs)
            rows.append([label] + [" / ".join(_mm(score(by[(s, c)])) if (s, c) in by else "-" for c in ADAPTIVE)
                                   for s in scen])
        lines += [_md_table(["variation"] + scen, rows)]
    lb = probes.get("learning_bands")
    if lb:
        scen = list(lb["times"])
        def cell(s, c, b):
            if c not in lb["times"][s]:
                return "-"
            v = lb["times"][s][c][b]
            return "never" if v is None else f"{v:.2f}"

        rows = [[f"{b} mm"] + [" / ".join(cell(s, c, b) for c in LEARNING_ORDER) for s in scen]
                + [lb["claims"][b]["verdict"]] for b in lb["bands"]]
        lines += ["### Learning time at finer bands", "",
                  "Learning time (s) of controls 1 / 3 / 2 (the claimed order, longest first) at each band, and "
                  "the verdict of (d) at that band:", "",
                  _md_table(["band"] + scen + ["(d)"], rows)]
    windows = probes.get("event_windows")
    if windows:
        rows = []
        for s, w in windows.items():
            for c, v in w.items():
                rows.append([s, f"{v['event_time']:g}", _short(c)]
                            + [_mm(v[k]) if v[k] is not None else "-" for k in ("before", "transient", "after")])
        lines += ["### Error around the events", "",
                  f"RMS end-effector error (mm) before the event, over the {EVENT_TRANSIENT:g} s after it, and "
                  "after that:", "",
                  _md_table(["motion", "event (s)", "control", "before", "transient", "after"], rows)]
    conv = probes.get("estimator_convergence")
    if conv:
        windows = list(conv[next(iter(conv))])
        rows = [[_short(c)] + [f"{v:.1e}" if v is not None else "-" for v in conv[c].values()] for c in conv]
        lines += ["### Estimator convergence", "",
                  "Median over the motions of the peak (over joints) |a-priori prediction error| "
                  "eps(k) = y'(k) - theta^(k-1)^T phi(k-1) (rad/s; m/s for joint_3) in each window:", "",
                  _md_table(["control"] + [f"{w} s" for w in windows], rows)]
    return lines


# The mechanism probe of claim (d): if every model is identified within a few samples because
# the data are noise-free and F(0) is large, a smaller F(0) (slower RLS) or noisy measurements
# should let the number of parameters show in the convergence time. Learning signal only.
WINDOW_PROBES = (
    Probe("gain_100", "F(0) = 100 I", {"initial_gain": 100.0}),
    Probe("gain_1", "F(0) = 1 I", {"initial_gain": 1.0}),
    Probe("noise_0.1", "sensor noise 0.1 mrad / 0.1 mm, seed 0", noise=1e-4),
)


def learning_window_probes(scenarios, adaptive, plant, bar=None) -> dict:
    """Claim (d) on the learning signal alone (runs cut at its end) under :data:`WINDOW_PROBES`."""
    out = {}
    for p in WINDOW_PROBES:
        ms = []
        for scenario in scenarios:
            if scenario.preamble <= 0:
                continue
            short = with_duration(scenario, scenario.preamble, plant.control_period)
            for c in adaptive:
                if bar is not None:
                    bar.set_postfix_str(f"{p.key}: {scenario.name}/{c} (learning signal)")
                log, recorders = run(short, c, plant, p, record=True)
                ms.append({"scenario": scenario.name, "controller": c, "status": log.status,
                           "convergence_time": convergence_time(recorders, plant.control_period,
                                                                scenario.preamble)})
                if bar is not None:
                    bar.update()
        out[p.key] = {"label": p.label, "runs": ms, "claim": claim_d(index(ms))}
    return out


# -- the command ---------------------------------------------------------------
def compute(scenarios: list[Scenario], controllers: list[str], plant: PlantConfig, band: float = BAND,
            probes: bool = True, progress: bool = True, figures: Path | None = None) -> dict:
    """Run everything; return {"inputs", "runs", "claims", "probes"} (and draw the figures into ``figures``)."""
    adaptive = [c for c in controllers if c in ADAPTIVE]
    probe_runs = sum(len(scenarios) * (len(controllers) if p.touches_baselines else len(adaptive))
                     for p in PROBES) if probes else 0
    reading_runs = sum(len(scenarios) * sum(r.touches(c) for c in controllers) for r in READINGS[1:])
    window_runs = len(scenarios) * len(adaptive) * len(WINDOW_PROBES) if probes else 0
    total = len(scenarios) * len(controllers) + probe_runs + reading_runs + window_runs
    runs, windows, convergence, lt_times = [], {}, {c: [] for c in adaptive}, {}
    with tqdm(total=total, unit="run", file=sys.stderr, disable=not progress) as bar:
        for scenario in scenarios:
            logs = {}
            for c in controllers:
                bar.set_postfix_str(f"{scenario.name}/{c}")
                log, recorders = run(scenario, c, plant, record=c in ADAPTIVE)
                runs.append(clean_metrics(log, scenario.name, c, band))
                logs[c] = log
                if c in ADAPTIVE:
                    runs[-1]["convergence_time"] = convergence_time(recorders, plant.control_period,
                                                                    scenario.preamble)
                    convergence[c].append(estimator_windows(recorders, plant.control_period))
                    lt_times.setdefault(scenario.name, {})[c] = learning_times(log, LEARNING_BANDS)
                    w = event_windows(log, scenario)
                    if w is not None:
                        windows.setdefault(scenario.name, {})[c] = w
                bar.update()
            if figures is not None:
                t0, t1, what = zoom_interval(scenario)
                plot_error_panels({LABELS.get(c, c): g for c, g in logs.items()}, figures / f"{scenario.name}.png",
                                  title=_figure_title(scenario.name), band=band,
                                  zoom=(t0, t1), zoom_label=f"magnified: {what}",
                                  colors={LABELS.get(c, c): COLORS.get(c) for c in logs})
        readings = {READINGS[0].key: {"label": READINGS[0].label, "estimator_input": READINGS[0].estimator_input,
                                      "actuator": READINGS[0].actuator, "runs": [compact(m) for m in runs]}}
        for r in READINGS[1:]:
            out = []
            for m in runs:
                if not r.touches(m["controller"]):
                    out.append(compact(m))
                    continue
                scenario = next(x for x in scenarios if x.name == m["scenario"])
                bar.set_postfix_str(f"{r.key}: {scenario.name}/{m['controller']}")
                log, recorders = run(scenario, m["controller"], plant, record=True, reading=r)
                out.append(compact(dict(clean_metrics(log, scenario.name, m["controller"], band),
                                        convergence_time=convergence_time(recorders, plant.control_period,
                                                                          scenario.preamble))))
                bar.update()
            readings[r.key] = {"label": r.label, "estimator_input": r.estimator_input, "actuator": r.actuator,
                               "runs": out}
        for v in readings.values():
            v["claims"] = evaluate_claims(v["runs"])
            v["settling"] = settling_claim(v["runs"])
        result_probes = {}
        if probes and adaptive:
            result_probes["learning_window"] = learning_window_probes(scenarios, adaptive, plant, bar)
        if probes:
            settings = {}
            default = list(readings[PROBE_READING]["runs"])
            for p in PROBES:
                rerun = controllers if p.touches_baselines else adaptive
                out = [m for m in default if m["controller"] not in rerun]
                bar.set_postfix_str(p.key)   # a controller parameter or the plant's sensor noise: the sweep runner
                out += [compact(m) for m in probe_metrics(p, scenarios, rerun, plant, band, bar.update)]
                order = {(s.name, c): i for i, (s, c) in enumerate((s, c) for s in scenarios for c in controllers)}
                out.sort(key=lambda m: order[(m["scenario"], m["controller"])])
                settings[p.key] = {"label": p.label, "overrides": p.overrides, "noise": p.noise,
                                   "runs": out, "claims": evaluate_claims(out)}
            result_probes["default_runs"] = default
            result_probes["default_claims"] = evaluate_claims(default)
            result_probes["settings"] = settings
    if probes and adaptive:
        bands = [f"{1e3 * b:g}" for b in LEARNING_BANDS]
        claims_at = {}
        for b, bval in zip(bands, LEARNING_BANDS):
            ms = [dict(compact(m), learning_time=lt_times[m["scenario"]][m["controller"]][b], learning_band=bval)
                  for m in runs if m["controller"] in ADAPTIVE]
            claims_at[b] = claim_d(index(ms))
        result_probes["learning_bands"] = {"bands": bands, "times": lt_times, "claims": claims_at}
        result_probes["event_windows"] = windows
        result_probes["estimator_convergence"] = {
            c: {w: float(np.median([v[w] for v in convergence[c] if v[w] is not None]))
                for w in convergence[c][0]} for c in adaptive if convergence[c]}
    return {"runs": runs, "claims": evaluate_claims(runs), "readings": readings, "probes": result_probes}


def _figure_title(name: str) -> str:
    fig = FIGURE.get(name)
    return f"{name}: end-effector and joint errors" + (f" (Fig. {fig} analogue)" if fig else "")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The Chapter 3 comparison (Sec. 3.3, Table 3.1): runs, "
                                "table, figures, metrics and the report page with computed verdicts.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="folder for table.md, metrics.json and the figures (created if missing)")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--scenario", nargs="+", default=list(SCENARIOS), metavar="NAME",
                   help="motions (default: every Chapter 3 motion)")
    p.add_argument("--controller", nargs="+", default=list(CONTROLLERS), metavar="NAME",
                   help="controllers (default: %(default)s)")
    p.add_argument("--duration", type=positive_number, metavar="SECONDS", help="shorten every run (tests)")
    p.add_argument("--band", type=positive_number, default=BAND, metavar="METERS",
                   help="learning-time band on the end-effector error (default %(default)s)")
    p.add_argument("--no-probes", action="store_true", help="skip the probe runs")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    plant = PlantConfig().validate()
    try:
        scenarios = [with_duration(load_scenario(s), args.duration, plant.control_period) for s in args.scenario]
        for c in args.controller:
            controller_type(c)
    except (ValueError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    controllers = list(dict.fromkeys(args.controller))
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    result = compute(scenarios, controllers, plant, args.band, probes=not args.no_probes,
                     progress=not args.quiet, figures=out)
    shortened = []
    if [s.name for s in scenarios] != list(SCENARIOS):
        shortened.append(f"motions {', '.join(s.name for s in scenarios)}")
    if controllers != list(CONTROLLERS):
        shortened.append(f"controllers {', '.join(controllers)}")
    if args.duration is not None:
        shortened.append(f"duration {args.duration:g} s")
    if args.band != BAND:
        shortened.append(f"band {1e3 * args.band:g} mm")
    if args.no_probes:
        shortened.append("no probes")
    result["inputs"] = {
        "command": COMMAND, "scenarios": [s.name for s in scenarios], "controllers": controllers,
        "band": args.band, "control_period": plant.control_period, "integration_step": plant.integration_step,
        "duration_override": args.duration, "shortened": "; ".join(shortened),
        "controller_config": _config_lines(controllers, scenarios[0].joints if scenarios else 3, plant),
        "zoom": {s.name: dict(zip(("t0", "t1", "what"), zoom_interval(s))) for s in scenarios},
    }
    result = {k: result[k] for k in ("inputs", "claims", "readings", "runs", "probes")}
    table = table_page(result["runs"], args.band)
    (out / "table.md").write_text(table)
    (out / "metrics.json").write_text(json.dumps(finite(result), indent=1, allow_nan=False) + "\n")
    if args.report is not None:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(report_markdown(result, out, args.report))
    if not args.quiet:
        print(table_markdown(result["runs"]), end="")
        for c in result["claims"]:
            print(f"({c['claim']}) {c['verdict']}: {_evidence(c)}")
        print(f"{PROG}: {len(result['runs'])} runs (+ probes) in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0 if all(m["status"] == FINISHED for m in result["runs"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
