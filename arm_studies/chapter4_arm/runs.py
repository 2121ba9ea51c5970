"""The runs of the Chapter 4 arm study, every setting from the ledger: the in-process engine's closed
loop (the one the ROS graph runs, bit for bit) under each controller, on the claim's scenario and the
Chapter 3 motions; the probes (on-line learning, a nudged start, the nets without recurrence)."""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from arm_graph.plotting import plot_comparison
from arm_studies.jsonable import finite
from arm_interfaces.yaml_io import load_json_text
from arm_runtime import train_dnn
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.arm import DEFAULT_EFFORT_LIMITS
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.metrics import ee_error
from stanford_arm_sim.scenario import load_scenario

from .claims import criterion, verdict
from .figures import plot_joints
from .readings import LEDGER

JOINTS = ARM_JOINTS


class _Recording:
    """A dnn controller whose one-step prediction errors e(k) = q'(k) - y^(k) are kept per sample."""

    def __init__(self, law):
        self.law, self.joints, self.centralized = law, law.joints, False
        self.errors: list[float] = []

    def reset(self, obs):
        self.law.reset(obs)

    def step(self, obs):
        out = self.law.step(obs)
        self.errors.append(float(out.diagnostics["prediction_error"]))
        return out


def _k0(ledger) -> int:
    return int(round(ledger.value("after") / ledger.value("period")))


def run(scenario: str, controller: str, overrides: dict, nudge: float = 0.0, ledger=LEDGER):
    """One run; ``nudge``: added to the start position of every joint (rad, m), for the sensitivity probe."""
    sc = load_scenario(scenario)
    if nudge:
        sc = dataclasses.replace(sc, initial_position=sc.initial_position + nudge)
    if controller == "dnn":
        overrides = {"online_learning": ledger.value("online_learning"), **overrides}
    cs = build_controllers(controller, JOINTS, ledger.value("period"), overrides=overrides)
    diag = {"floor_hits": 0, "equilibrium_failures": 0, "held_commands": 0}
    if controller != "dnn":
        return run_closed_loop(sc, cs), diag
    rec = [_Recording(c) for c in cs]
    log = run_closed_loop(sc, rec)
    k0 = _k0(ledger)
    for c in cs:
        diag["floor_hits"] += c.floor_hits
        diag["equilibrium_failures"] += c.model.equilibrium_failures
        diag["held_commands"] += c.held_commands
    # One-step prediction error of the identified models along the run (from sample 1 on), per joint.
    with np.errstate(over="ignore"):       # a diverging probe's errors overflow: inf, not a warning
        diag["prediction_rms"] = [float(np.sqrt(np.mean(np.square(r.errors[1:])))) for r in rec]
        diag["prediction_rms_after"] = [float(np.sqrt(np.mean(np.square(r.errors[k0:])))) for r in rec]
    diag["prediction_median_after"] = [float(np.median(np.abs(r.errors[k0:]))) for r in rec]
    diag["floor_hits_per_joint"] = [c.floor_hits for c in cs]
    return log, diag


def metrics_of(log, diag: dict, ledger=LEDGER) -> dict:
    """The claim's numbers of one run, the end effector's and each joint's over the same samples (t >= 0.2 s,
    up to the last finite one), so that the two readings of ``space`` judge one window."""
    ok = np.all(np.isfinite(log.position), axis=1)
    ee = ee_error(log.position[ok], log.ref_position[ok])
    joint = np.abs(log.position[ok] - log.ref_position[ok])
    k0, period = _k0(ledger), ledger.value("period")
    after, joint_after = ee[k0:], joint[k0:]
    limit = ledger.value("saturated") * np.array(DEFAULT_EFFORT_LIMITS[:3])
    sat_per_joint = np.sum(np.abs(log.effort[k0 + 1:]) >= limit, axis=0)
    sat_after = int(np.sum(sat_per_joint))
    out = {"status": log.status, "window_s": [k0 * period, (k0 + after.size - 1) * period] if after.size else [],
           "initial_ee_error": float(ee[0]),
           "time_of_max_after": float((k0 + int(np.argmax(after))) * period) if after.size else math.nan,
           "rms_ee_after": float(np.sqrt(np.mean(after**2))) if after.size else math.nan,
           "max_ee_after": float(after.max()) if after.size else math.nan,
           "rms_ee_all": float(np.sqrt(np.mean(ee**2))), "saturations": [int(s) for s in log.saturations],
           "saturated_samples_after": sat_after, "saturated_samples_after_per_joint": sat_per_joint.tolist(),
           "initial_joint_error": joint[0].tolist(),
           "rms_joint_error_after": np.sqrt(np.mean(joint_after**2, axis=0)).tolist() if after.size else [math.nan] * 3,
           "max_joint_error_after": joint_after.max(axis=0).tolist() if after.size else [math.nan] * 3,
           "time_of_max_joint_after": ((k0 + np.argmax(joint_after, axis=0)) * period).tolist() if after.size
           else [math.nan] * 3}
    out.update(diag)
    return out


def _scenario_runs(scenario: str, out: Path, progress: bool, ledger) -> dict:
    """Every controller (and on the claim's scenario every probe) on one scenario, and its figures."""
    main, controllers, probes = ledger.values("main", "controllers", "probes")
    results, logs = {}, {}
    for label, (ctl, ov) in list(controllers.items()) + (list(probes.items()) if scenario == main else []):
        log, diag = run(scenario, ctl, ov, ledger=ledger)
        results[label] = metrics_of(log, diag, ledger)
        if label in controllers:
            logs[label] = log
        if progress:
            m = results[label]
            print(f"{scenario:18s} {label:30s} {m['status']:9s} RMS after 0.2 s {1e3 * m['rms_ee_after']:9.3f} mm",
                  file=sys.stderr)
    if scenario == main:
        plot_joints(logs["dnn"], out / f"{main}_joints.png", JOINTS, ledger.value("after"))
    plot_comparison(logs, out / f"{scenario}.png", title=f"{scenario}: end-effector error")
    return results


def study(out: Path, progress: bool = True, motions=None, ledger=LEDGER) -> dict:
    """Every run; ``motions``: the Chapter 3 scenarios besides the claim's (None: the ledger's)."""
    out.mkdir(parents=True, exist_ok=True)
    main, controllers, probes = ledger.values("main", "controllers", "probes")
    motions = tuple(ledger.value("motions") if motions is None else motions)
    scenarios = (main,) + motions
    results = {scenario: _scenario_runs(scenario, out, progress, ledger) for scenario in scenarios}
    nudge = ledger.value("nudge")
    ee_ledger = ledger.replaced(space=ledger["space"].alternatives[0])
    doc = {"after_s": ledger.value("after"), "criterion": criterion(ledger), "criterion_ee": criterion(ee_ledger),
           "motions": list(motions),
           "controllers": {k: [c, o] for k, (c, o) in controllers.items()},
           "probes": {k: [c, o] for k, (c, o) in probes.items()}, "runs": results,
           "verdict": verdict(results[main]["dnn"], ledger),
           "verdict_static": verdict(results[main]["dnn static"], ledger),
           "verdict_ee": verdict(results[main]["dnn"], ee_ledger),
           "verdict_ee_static": verdict(results[main]["dnn static"], ee_ledger),
           "sensitivity": {"nudge": nudge, "runs": {
               sc: {label: metrics_of(*run(sc, *controllers[label], nudge=nudge, ledger=ledger), ledger)
                    for label in ledger.value("sensitive")}
               for sc in scenarios}},
           "no_recurrence": no_recurrence(scenarios, ledger)}
    (out / "metrics.json").write_text(json.dumps(finite(doc), indent=1, allow_nan=False) + "\n")
    return doc


@functools.lru_cache(maxsize=1)
def _no_recurrence_weights() -> str:
    """The weights file of the W = 0 probe (deterministic: trained once per process)."""
    config = train_dnn.config_from()
    config["w0"], config["mu"] = 0.0, (config["mu"][0], 0.0, config["mu"][2])
    return train_dnn.render(train_dnn.build_document(config))


def no_recurrence(scenarios, ledger=LEDGER) -> dict:
    """The probe "W = 0": the dynamical nets trained by the same command with W(0) = 0 and mu2 = 0, so
    that W stays 0 and each net is the linear map c^T B z of its inputs (output c^T u*); then the same runs."""
    text = _no_recurrence_weights()
    doc = load_json_text(text, "the no-recurrence weights")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "no_recurrence.json"
        path.write_text(text)
        runs = {sc: metrics_of(*run(sc, "dnn", {"weights_file": str(path)}, ledger=ledger), ledger)
                for sc in scenarios}
    return {"command": doc["command"],
            "training_mse": {j: doc["joints"][j]["training"]["dynamic"]["mse_after_training"] for j in JOINTS},
            "runs": runs}
