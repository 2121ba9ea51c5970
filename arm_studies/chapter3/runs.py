"""The runs of the Chapter 3 comparison, every setting from the ledger: one closed-loop run of the in-process engine
(the loop the ROS graph runs) per motion x controller under a reading; the alternative readings and the learning
signal probe as :class:`~arm_graph.sweep_study.StudyRun` (:func:`study_run`); the forgetting and noise probes on
the closed-loop sweep runner (:mod:`arm_graph.sweep`)."""
from __future__ import annotations

import math

import numpy as np

from arm_graph.experiment import run_metrics, with_duration
from arm_graph.sweep import run_many
from arm_graph.sweep_spec import RunSpec
from arm_graph.sweep_study import StudyRun
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import Scenario, load_scenario

from .readings import LEDGER
from .wrappers import Noisy, Recorder, SensorNoise, VoltageDrive

STUDY_RUN = "arm_studies.chapter3.runs:study_run"
# What a study run needs of the ledger (it runs in a worker from its configuration alone).
SETTINGS = ("period", "integration_step", "actuator", "estimator_input", "adaptive", "motor_mrac", "dither",
            "band", "convergence_fraction", "convergence_start", "learning_signal", "noise_seed")


def settings_of(ledger=LEDGER) -> dict:
    return {name: ledger.value(name) for name in SETTINGS}


def plant_of(settings: dict, actuator: str | None = None) -> PlantConfig:
    return PlantConfig(control_period=settings["period"], integration_step=settings["integration_step"],
                       actuator=actuator or settings["actuator"]).validate()


def reading_of(settings: dict, changes: dict) -> tuple[str, str]:
    """(actuator, estimator input) of a reading that changes ``changes`` from the text's."""
    return (changes.get("actuator", settings["actuator"]), changes.get("estimator_input", settings["estimator_input"]))


def touches(settings: dict, changes: dict, controller: str) -> bool:
    """Whether ``controller``'s runs differ under the reading ``changes`` from the text's."""
    actuator, estimator_input = reading_of(settings, changes)
    if actuator != settings["actuator"]:
        return True
    return controller in settings["adaptive"] and estimator_input != settings["estimator_input"]


def mrac_overrides(settings: dict, actuator: str, estimator_input: str, extra: dict | None = None) -> dict:
    """The MRAC's parameters from the ledger: the dither, the DC motor values on that plant, the estimator input,
    then a probe's ``extra``."""
    motor = settings["motor_mrac"] if actuator == "dc_motor" else {}
    return dict(settings["dither"], **motor, estimator_input=estimator_input, **(extra or {}))


def scenario_of(name: str, duration: float | None, settings: dict) -> Scenario:
    """A motion, shortened to ``duration``; its preamble must be the ledger's learning signal."""
    scenario = with_duration(load_scenario(name), duration, settings["period"])
    if not math.isclose(scenario.preamble, settings["learning_signal"]):
        raise ValueError(f"scenario {name}: its preamble {scenario.preamble:g} s is not the learning signal "
                         f"of the ledger ({settings['learning_signal']:g} s)")
    return scenario


def run(scenario: Scenario, controller: str, settings: dict, changes: dict | None = None, extra: dict | None = None,
        noise: float = 0.0, record: bool = False):
    """One closed-loop run under the reading ``changes`` (None: the text's) with a probe's MRAC ``extra`` and
    sensor ``noise``; returns (log, recorders or None)."""
    actuator, estimator_input = reading_of(settings, changes or {})
    plant = plant_of(settings, actuator)
    adaptive = controller in settings["adaptive"]
    overrides = mrac_overrides(settings, actuator, estimator_input, extra) if adaptive else None
    controllers = build_controllers(controller, joint_names(scenario.joints), plant.control_period, None, overrides)
    if actuator == "dc_motor" and not adaptive:
        controllers = [VoltageDrive(c, plant.motors) for c in controllers]
    if noise:
        shared = SensorNoise(noise, plant.control_period, settings["noise_seed"])
        controllers = [Noisy(c, shared) for c in controllers]
    recorders = None
    if record:
        recorders = controllers = [Recorder(c) for c in controllers]
    return run_closed_loop(scenario, controllers, plant), recorders


def clean_metrics(log, scenario: str, controller: str, band: float) -> dict:
    """:func:`arm_graph.experiment.run_metrics` without the wall time (the files must be reproducible)."""
    m = run_metrics(log, scenario, controller, band)
    m.pop("wall_time", None)
    return m


def compact(m: dict) -> dict:
    """The part of a run's metrics the claim evaluators use."""
    return {k: m[k] for k in ("scenario", "controller", "status", "rms_ee_error", "max_ee_error",
                              "learning_time", "learning_band", "convergence_time") if k in m}


def convergence_time(recorders, period: float, window: float, fraction: float, start: int) -> float | None:
    """Claim (d)'s convergence time from the recorded a-priori prediction errors of every joint: per joint, P =
    the peak |eps| over samples 1..``start``; the joint has converged at the first sample of the learning signal
    [0, ``window``) from which |eps| stays at or below ``fraction`` P to its end; the run's time is its slowest
    joint's, None ("not within the learning signal") if a joint never gets there."""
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


def converged(recorders, settings: dict, window: float) -> float | None:
    return convergence_time(recorders, settings["period"], window, settings["convergence_fraction"],
                            settings["convergence_start"])


def study_run(config: dict) -> dict:
    """A study run of the reading grid or the learning-signal probe, from its configuration alone:
    ``{"scenario", "duration", "controller", "changes", "extra", "noise", "cut", "settings"}``. ``cut``: the run
    ends with the learning signal and only its convergence time is kept."""
    settings = config["settings"]
    scenario = scenario_of(config["scenario"], config["duration"], settings)
    if config["cut"]:
        scenario = with_duration(scenario, scenario.preamble, settings["period"])
    log, recorders = run(scenario, config["controller"], settings, config["changes"], config["extra"],
                         config["noise"], record=True)
    window = converged(recorders, settings, scenario.preamble)
    if config["cut"]:
        return {"scenario": config["scenario"], "controller": config["controller"], "status": log.status,
                "convergence_time": window}
    return compact(dict(clean_metrics(log, config["scenario"], config["controller"], settings["band"]),
                        convergence_time=window))


def study_runs(pairs, duration, ledger=LEDGER, changes=None, extra=None, noise=0.0, cut=False) -> list[StudyRun]:
    """One :class:`StudyRun` per (motion, controller) of ``pairs``, in that order."""
    settings = settings_of(ledger)
    return [StudyRun(STUDY_RUN, {"scenario": s, "duration": duration, "controller": c, "changes": changes or {},
                                 "extra": extra or {}, "noise": noise, "cut": cut, "settings": settings})
            for s, c in pairs]


def probe_specs(extra: dict, noise: float, scenarios, controllers, ledger=LEDGER) -> list[RunSpec]:
    """A forgetting or noise probe as sweep runs on the probes' reading: the MRAC parameters as controller
    parameters, the noise as the plant's sensor noise (sigma, velocity sqrt(2) sigma / T, the ledger's seed: the
    draws of :class:`.wrappers.SensorNoise`)."""
    settings = settings_of(ledger)
    changes = next(ch for key, _, ch in ledger.value("readings") if key == ledger.value("probe_reading"))
    actuator, estimator_input = reading_of(settings, changes)
    if actuator != "torque":
        raise ValueError(f"probe_reading: the sweep runner runs the torque-driven plant only, not {actuator!r}")
    plant = {"control_period": settings["period"], "integration_step": settings["integration_step"]}
    if noise:
        plant.update(sensor_noise=noise, noise_seed=settings["noise_seed"])
    params = mrac_overrides(settings, actuator, estimator_input, extra)
    return [RunSpec(scenario=s.source or s.name, controller=c, duration=s.duration, band=settings["band"],
                    params=tuple(sorted((params if c in settings["adaptive"] else {}).items())),
                    plant=tuple(sorted(plant.items())))
            for s in scenarios for c in controllers]


def probe_metrics(extra: dict, noise: float, scenarios, controllers, ledger=LEDGER, done=None) -> list[dict]:
    """:func:`clean_metrics` of every scenario x controller run of a probe, in that order, by the sweep runner."""
    results = run_many(probe_specs(extra, noise, scenarios, controllers, ledger), serial=True,
                       on_result=None if done is None else lambda i, r: done())
    for r in results:
        if r.metrics is None:
            raise RuntimeError(f"probe {extra or noise}: {r.error}")
    return [r.metrics for r in results]
