"""The composite task of Sec. 3.5.4 (Figs. 3.19-3.21): switched against fixed control, rules against the net.

::

    python -m arm_studies.composite --out docs/composite --report docs/composite_report.md

runs the 3.6 s ``composite`` scenario (mismatched start, coupling-rich motion,
grasp at 2.4 s, effective-inertia-rich motion, power failure at 3.0 s) with the
in-process engine (the loop the ROS graph runs) under

* control 1 only (``mrac1``) and control 2 only (``mrac2``);
* the decentralized MRAC starting on control 2, switched by the rule base
  with one selection for all joints (``rules``, :data:`SELECTION`, the text's
  reading; bundled ``config/supervisor.yaml``, whose thresholds
  ``arm_fix_thresholds`` fixes from the training scenarios alone - rerun here
  first and compared with the file) and per joint by the trained classifier
  (``classifier``, bundled ``config/classifier.json``);
* the rule-switched run under the alternative readings (per-joint selection,
  Rule 2's literal form, the parameter rule on, the estimators told the
  applied input), each against the fixed controls with the same input;
* (probe) the switching schedule the dissertation describes for this task, all
  joints together: control 2 for t < 0.4 s, control 1 for 0.4-2.58 s, control 2
  for 2.58-3.0 s, control 1 from 3.0 s (as ``ParameterChange``s);

and writes into ``--out``: ``reference.png`` (Fig. 3.19 analogue: the desired
trajectories), ``error.png`` (Figs. 3.20-3.21: end-effector error of the runs
on one figure, full and magnified, switching instants marked),
``switching.png`` (variant against time per joint, rules and classifier),
``metrics.json`` (every number of the report except the wall times) and the
decisions of both supervised runs (``decisions_<unit>.csv``, the format of
``arm_experiment``). ``--report`` writes the page; every verdict on it is
computed here from the measured metrics.

Agreement of the classifier with the rule base is measured three ways: teacher
forced on the data sets of ``arm_train_classifier`` (read from the weights
file, training and held-out scenarios), closed loop on the classifier's own
composite run (the rule base observing the same samples and diagnostics and
deciding in parallel; its decisions are not applied: the run is the plain
classifier run, bit for bit, checked), and as the fraction of samples on which
the rules-switched and the classifier-switched runs use the same variant.

Decision time: every sample's observation and diagnostics of the rules run are
replayed through each unit's ``decide`` (``--timing-repeats`` times, after a
warm-up), timed with ``time.perf_counter``; the report gives the median over
repetitions of the mean time per sample. These are wall times of this machine
and vary from run to run; they are printed and on the report page, never in
``metrics.json``.

Probes (``--no-probes`` skips them): classifiers trained with the default
command at other seeds and with back-propagation, each measured the same way
(held-out agreement, classifier-switched composite run), to show how much the
result depends on the one net that is bundled; and a regeneration of the
bundled weights file with the default command, compared byte for byte.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from arm_studies.chapter3 import MOTOR_MRAC
from arm_studies.jsonable import finite
from arm_runtime.engine import ParameterChange, build_controllers, run_closed_loop
from stanford_arm_sim.metrics import ee_error, tracking_metrics
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import load_scenario

from rule_supervisor.base import Decision, Supervisor
from rule_supervisor.classifier import ClassifierSupervisor, default_weights_file, features, load_document
from rule_supervisor.registry import build_supervisor, default_params_file
from arm_runtime import thresholds as threshold_procedure
from rule_supervisor import state_classifier as sc_mod
from arm_runtime.train_classifier import HELD_OUT, TRAINING, agreement_stats

PROG = "python -m arm_studies.composite"
COMMAND = f"{PROG} --out docs/composite --report docs/composite_report.md"
SCENARIO = "composite"
JOINTS = ARM_JOINTS
BAND = 1e-3              # m: learning-time band (as the Chapter 3 report)
AFTER = 0.4              # s: "after the start": the mismatched start is worked off by then
ZOOM = (0.2, 3.6)        # s: the magnified panel (Fig. 3.20.b: t > 0.2 s)
PEAK_WINDOW = 0.15       # s after the last failed sample left out of the magnified panel's scale
# The dissertation's timeline for this task (Sec. 3.5.4), all joints together: (from t, variant).
SCHEDULE = ((0.0, 2), (0.4, 1), (2.58, 2), (3.0, 1))
RUNS = (("control 1 only", "mrac1", None), ("control 2 only", "mrac2", None),
        ("rule-switched", "mrac2", "rules"), ("classifier-switched", "mrac2", "classifier"),
        ("dissertation's schedule", "mrac2", "schedule"))
FIXED = ("control 1 only", "control 2 only")
SWITCHED = ("rule-switched", "classifier-switched")
COLORS = {"control 1 only": "tab:blue", "control 2 only": "tab:orange", "rule-switched": "tab:green",
          "classifier-switched": "tab:red", "dissertation's schedule": "tab:gray"}
PROBE_SEEDS = (1, 2, 3, 4)
RANDOM_SEEDS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9)
RANDOM_P1, RANDOM_DWELL = 0.25, 5     # the null model: control 1 a quarter of the time, m_1 = 5 samples
TIMING_REPEATS = 30
# The text's reading of the composite task (Sec. 3.5.4, OCR 4084-4087: "all three joints were
# required to make the same selection of adaptive control algorithm at any given instant"): the
# rule-switched run makes one selection for all joints. The classifier stays per joint (its nets
# are trained on the per-joint rule base, the bundled file's selection).
SELECTION = "common"
FAILURE_WINDOW = (3.0, 3.3)   # s: the power failure at 3.0 s and its transient


def rules_unit(period: float, **overrides) -> Supervisor:
    """The bundled rule base with the study's selection (``overrides`` on top)."""
    return build_supervisor("rules", JOINTS, period, overrides=dict({"selection": SELECTION}, **overrides))


# -- runs ----------------------------------------------------------------------------
class _Shadow(Supervisor):
    """Acts as ``unit`` (its decisions are the ones applied); ``observer`` decides on the same
    samples and diagnostics and its decisions are only recorded."""

    def __init__(self, unit: Supervisor, observer: Supervisor):
        self.unit, self.observer = unit, observer
        self.name = unit.name
        self.observed = []

    def reset(self, obs, variants):
        self.unit.reset(obs, variants)
        self.observer.reset(obs, variants)

    def decide(self, obs, diagnostics):
        out = self.unit.decide(obs, diagnostics)
        self.observed.append([d.variant for d in self.observer.decide(obs, diagnostics)])
        return out


class _Replay(Supervisor):
    """Records every (observation, diagnostics) the wrapped unit sees, for the timing replay."""

    def __init__(self, unit: Supervisor):
        self.unit = unit
        self.name = unit.name
        self.start = None
        self.samples = []

    def reset(self, obs, variants):
        self.start = (obs, dict(variants))
        self.unit.reset(obs, variants)

    def decide(self, obs, diagnostics):
        self.samples.append((obs, {j: dict(d) for j, d in diagnostics.items()}))
        return self.unit.decide(obs, diagnostics)


class RandomSwitching(Supervisor):
    """Null model for the probes: every ``dwell`` samples each joint draws control 1 with
    probability ``p1``, else control 2, from ``numpy.random.default_rng(seed)``; it looks at nothing."""

    name = "random"

    def __init__(self, seed: int, p1: float = RANDOM_P1, dwell: int = RANDOM_DWELL):
        self.seed, self.p1, self.dwell = seed, p1, dwell
        self.rng, self.current = None, None

    def reset(self, obs, variants):
        self.rng = np.random.default_rng(self.seed)
        self.current = [int(variants[j]) for j in JOINTS]

    def decide(self, obs, diagnostics):
        if (obs.k + 1) % self.dwell == 0:
            self.current = [1 if u < self.p1 else 2 for u in self.rng.random(len(JOINTS))]
        return [Decision(j, v, "random") for j, v in zip(JOINTS, self.current)]


def schedule_changes(period: float) -> tuple[ParameterChange, ...]:
    """The dissertation's timeline (:data:`SCHEDULE`) as variant changes of every joint."""
    return tuple(ParameterChange(int(round(t / period)), j, {"variant": v})
                 for t, v in SCHEDULE[1:] for j in JOINTS)


def run(controller: str, supervisor=None, changes=(), plant: PlantConfig | None = None, overrides=None):
    plant = (plant or PlantConfig()).validate()
    return run_closed_loop(load_scenario(SCENARIO),
                           build_controllers(controller, JOINTS, plant.control_period, None, overrides),
                           plant, changes=tuple(changes), supervisor=supervisor)


def metrics_of(log) -> dict:
    """RMS / max end-effector error over the run and after :data:`AFTER`, learning time, switching."""
    whole = tracking_metrics(log.t, log.position, log.ref_position, log.saturations, BAND)
    late = log.t >= AFTER - 1e-9
    after = tracking_metrics(log.t[late], log.position[late], log.ref_position[late])
    v = log.variant[:-1]
    return {"status": log.status, "rms_ee_error": whole["rms_ee_error"], "max_ee_error": whole["max_ee_error"],
            "rms_ee_error_after": after["rms_ee_error"], "max_ee_error_after": after["max_ee_error"],
            "learning_time": whole["learning_time"], "rms_joint_error": whole["rms_joint_error"],
            "switches": [int(n) for n in (np.diff(v, axis=0) != 0).sum(axis=0)],
            "control_1_fraction": [float(f) for f in (v == 1).mean(axis=0)],
            "saturations": whole["saturations"]}


def switch_times(log) -> dict:
    """{joint: [(t, new variant), ...]} where the variant in force changes."""
    out = {}
    for i, j in enumerate(log.joint_names):
        v = log.variant[:-1, i]
        ks = np.nonzero(np.diff(v))[0] + 1
        out[j] = [(float(log.t[k]), int(v[k])) for k in ks]
    return out


def schedule_variant(t: np.ndarray) -> np.ndarray:
    out = np.zeros(len(t), dtype=int)
    for t0, v in SCHEDULE:
        out[t >= t0 - 1e-9] = v
    return out


def run_all(classifier: ClassifierSupervisor, plant: PlantConfig, progress: bool = True) -> dict:
    """Every run of the table; the classifier run with the rule base shadowing it."""
    logs, extra = {}, {}
    with tqdm(total=len(RUNS) + 1, unit="run", file=sys.stderr, disable=not progress, desc=PROG) as bar:
        for label, controller, unit in RUNS:
            bar.set_postfix_str(label)
            if unit is None:
                logs[label] = run(controller, plant=plant)
            elif unit == "schedule":
                logs[label] = run(controller, changes=schedule_changes(plant.control_period), plant=plant)
            elif unit == "rules":
                replay = _Replay(rules_unit(plant.control_period))
                logs[label] = run(controller, replay, plant=plant)
                extra["replay"] = replay
            else:
                shadow = _Shadow(classifier, build_supervisor("rules", JOINTS, plant.control_period))
                logs[label] = run(controller, shadow, plant=plant)
                extra["shadow"] = shadow.observed
            bar.update()
        bar.set_postfix_str("classifier (no shadow)")
        plain = run("mrac2", classifier, plant=plant)
        bar.update()
    c = logs["classifier-switched"]
    extra["shadow_is_plain"] = (plain.position.tobytes() == c.position.tobytes()
                                and plain.variant.tobytes() == c.variant.tobytes() and plain.decisions == c.decisions)
    return {"logs": logs, **extra}


# -- agreement and verdicts ------------------------------------------------------------
def closed_loop_agreement(log, observed) -> dict:
    """The classifier's decisions of its own run against the shadowing rule base's."""
    mine = np.array([[v for _, _, v, _, _ in log.decisions[k * len(JOINTS):(k + 1) * len(JOINTS)]]
                     for k in range(len(observed))])
    theirs = np.array(observed)
    return {"samples": int(theirs.shape[0]),
            "overall": float(np.mean(mine == theirs)),
            "per_joint": {j: float(np.mean(mine[:, i] == theirs[:, i])) for i, j in enumerate(JOINTS)},
            "rules_control_1": [int(n) for n in (theirs == 1).sum(axis=0)],
            "classifier_control_1": [int(n) for n in (mine == 1).sum(axis=0)]}


def same_variant(a, b) -> dict:
    va, vb = a.variant[:-1], b.variant[:-1]
    return {"overall": float(np.mean(va == vb)),
            "per_joint": {j: float(np.mean(va[:, i] == vb[:, i])) for i, j in enumerate(JOINTS)}}


def threshold_check() -> dict:
    """Rerun the threshold procedure (training scenarios only) and compare with the bundled file."""
    fixed = threshold_procedure.fix()
    return {"reproduced": threshold_procedure.render(fixed) == default_params_file().read_text(),
            "evidence": fixed["evidence"]}


def rule_readings(plant: PlantConfig, candidate: dict, progress: bool = True) -> list[dict]:
    """The rule-switched run under the text's reading and the alternatives, each against the fixed
    controls with the same estimator input (thresholds as fixed from the training scenarios)."""
    literal = {f"{j}.acc_jump": 0.0 for j in JOINTS}
    parameter_rule = {f"{j}.{k}": v for j, c in candidate.items() for k, v in c.items()}
    applied = {"estimator_input": "applied"}
    motor = dataclasses.replace(plant, actuator="dc_motor")
    variants = [
        ("text's reading: common selection, thresholds as fixed", {}, None, plant),
        ("per-joint selection", {"selection": "per_joint"}, None, plant),
        ("Rule 2 literal (any sign change of y''_d), common", literal, None, plant),
        ("parameter rule on (its candidate thresholds), common", parameter_rule, None, plant),
        ("estimators see the applied input, common", {}, applied, plant),
        ("estimators see the applied input, per joint", {"selection": "per_joint"}, applied, plant),
        ("DC motor plant (voltages; MRAC as in the Chapter 3 report), common", {}, MOTOR_MRAC, motor),
        ("DC motor plant, estimators see the applied input, common", {}, dict(MOTOR_MRAC, **applied), motor),
    ]
    def failure_window(log) -> float:
        e = ee_error(log.position, log.ref_position)
        mask = (log.t >= FAILURE_WINDOW[0] - 1e-9) & (log.t < FAILURE_WINDOW[1] - 1e-9)
        return float(np.sqrt(np.mean(e[mask] ** 2)))

    def switched_at_failure(log) -> bool:
        k = int(round(FAILURE_WINDOW[0] / plant.control_period))
        return bool((log.variant[k:k + 6] != log.variant[k - 1]).any())

    fixed, out = {}, []
    with tqdm(total=len(variants) + 8, unit="run", file=sys.stderr, disable=not progress,
              desc=f"{PROG} readings") as bar:
        for label, sup, ctrl, pl in variants:
            key = json.dumps([ctrl, pl.actuator], sort_keys=True)
            if key not in fixed:
                fixed[key] = {}
                for name, c in (("control 1 only", "mrac1"), ("control 2 only", "mrac2")):
                    log = run(c, plant=pl, overrides=ctrl)
                    fixed[key][name] = dict(metrics_of(log), failure_window=failure_window(log))
                bar.update(2)
            log = run("mrac2", rules_unit(pl.control_period, **sup), plant=pl, overrides=ctrl)
            m = dict(metrics_of(log), failure_window=failure_window(log), switched_at_failure=switched_at_failure(log))
            bar.update()
            row = {"label": label, "metrics": m, "fixed": fixed[key]}
            for k in ("rms_ee_error", "rms_ee_error_after"):
                row[f"beats_both_{k}"] = all(m[k] < f[k] for f in fixed[key].values())
            out.append(row)
    return out


STATE_KAPPA_GOAL = 0.6   # issue 10: Cohen's kappa against the rule base on the held-out scenarios


def state_classifier_study(plant: PlantConfig, progress: bool = True) -> dict:
    """Beyond the dissertation (:mod:`rule_supervisor.state_classifier`): nets given the rules'
    state, trained on the training scenarios' rule-base runs, measured teacher forced on the
    held-out scenarios and closed loop on the composite task. Returns the numbers and the nets."""
    period = plant.control_period
    data = {}
    names = [n for n, _ in TRAINING] + list(HELD_OUT)
    for name in tqdm(names, unit="run", file=sys.stderr, disable=not progress, desc=f"{PROG} state classifier"):
        teacher = sc_mod.FeatureTeacher(build_supervisor("rules", JOINTS, period),
                                        build_supervisor("rules", JOINTS, period))
        run_closed_loop(load_scenario(name), build_controllers("mrac2", JOINTS, period), plant, supervisor=teacher)
        data[name] = (np.array(teacher.x), np.array(teacher.y))
    train_names = [n for n, _ in TRAINING]
    X = np.concatenate([data[n][0] for n in train_names])
    Y = np.concatenate([data[n][1] for n in train_names])
    nets = sc_mod.train(X, Y, JOINTS)
    out = {"sizes": list(sc_mod.SIZES), "features": list(sc_mod.FEATURES), "kappa_goal": STATE_KAPPA_GOAL}
    for key, group in (("training", train_names), ("held_out", list(HELD_OUT))):
        Xg = np.concatenate([data[n][0] for n in group])
        Yg = np.concatenate([data[n][1] for n in group])
        pred = sc_mod.classify(nets, Xg, JOINTS)
        out[key] = {"overall": agreement_stats(pred, Yg),
                    "per_scenario": {n: agreement_stats(sc_mod.classify(nets, data[n][0], JOINTS), data[n][1])
                                     for n in group}}
    unit = sc_mod.StateClassifierSupervisor(build_supervisor("rules", JOINTS, period), nets)
    out["composite_run"] = metrics_of(run("mrac2", unit, plant=plant))
    return {"result": out, "nets": nets}


def verdicts(m: dict) -> list[dict]:
    """For each switched run: does it beat both fixed controls (lower RMS end-effector error),
    over the whole run and after :data:`AFTER`?"""
    out = []
    for label in SWITCHED + ("dissertation's schedule",):
        for key, what in (("rms_ee_error", "whole run"), ("rms_ee_error_after", f"after {AFTER:g} s")):
            fixed = {f: m[f][key] for f in FIXED}
            value = m[label][key] if m[label]["status"] == FINISHED else math.inf
            out.append({"run": label, "window": what, "rms_ee_error": value, "fixed": fixed,
                        "beats_both": all(value < v for v in fixed.values()),
                        "beats": [f for f, v in fixed.items() if value < v]})
    return out


# -- timing -----------------------------------------------------------------------------
def time_decisions(units: dict, replay: _Replay, repeats: int) -> dict:
    """Median over ``repeats`` of the mean wall time per sample of ``unit.decide`` (seconds),
    replaying the recorded samples; one warm-up pass first."""
    out = {}
    obs0, variants0 = replay.start
    samples = replay.samples
    clock = time.perf_counter
    for name, unit in units.items():
        per = []
        for r in range(repeats + 1):
            unit.reset(obs0, variants0)
            total = 0.0
            for obs, diag in samples:
                t0 = clock()
                unit.decide(obs, diag)
                total += clock() - t0
            if r:
                per.append(total / len(samples))
        out[name] = {"median": statistics.median(per), "min": min(per), "max": max(per),
                     "samples": len(samples), "repeats": repeats}
    return out


class _PerNet(Supervisor):
    """The classifier evaluated net by net with ``Mlp.forward`` (timing reference only)."""

    name = "classifier (Mlp.forward per net)"

    def __init__(self, cls: ClassifierSupervisor):
        self.cls = cls

    def reset(self, obs, variants):
        pass

    def decide(self, obs, diagnostics):
        x = features(obs)
        out = []
        for j in self.cls.joint_names:
            score = float(self.cls.nets[j].forward(x)[0])
            out.append(Decision(j, 1 if score < self.cls.threshold else 2, "classifier", score))
        return out


# -- probes -----------------------------------------------------------------------------
def _probe(task):
    """One probe, in a worker process: train with ``config`` and measure it."""
    from arm_runtime import train_classifier as tc

    key, config, parts, period = task
    doc = tc.build_document(config, progress=False, parts=parts)
    out = {"key": key, "config": config, "command": doc["command"]}
    if key == "bundled":
        text = tc.render(doc)
        out["identical"] = text == default_weights_file().read_text()
        return out
    cls = ClassifierSupervisor.from_document(doc, JOINTS, period=period)
    log = run("mrac2", cls)
    out["metrics"] = metrics_of(log)
    out["agreement"] = {w: {"overall": doc["agreement"][w]["overall"]["agreement"],
                            "kappa": doc["agreement"][w]["overall"]["kappa"],
                            "per_joint": {j: doc["agreement"][w]["per_joint"][j]["agreement"] for j in JOINTS},
                            "recall_control_1": doc["agreement"][w]["overall"]["recall_control_1"],
                            "composite": (doc["agreement"][w]["per_scenario"].get(SCENARIO, {})
                                          .get("overall", {}).get("agreement"))}
                        for w in ("training", "held_out")}
    out["final_mse"] = {j: doc["training"]["per_joint"][j]["mse_curve"][-1] for j in JOINTS}
    return out


def random_probe(plant: PlantConfig, metrics: dict, progress: bool = True) -> dict:
    """The null model (:class:`RandomSwitching`) at :data:`RANDOM_SEEDS`: does switching at random
    beat both fixed controls too?"""
    runs = []
    for seed in tqdm(RANDOM_SEEDS, unit="run", file=sys.stderr, disable=not progress, desc="random switching"):
        runs.append({"seed": seed, **metrics_of(run("mrac2", RandomSwitching(seed), plant=plant))})
    out = {"p1": RANDOM_P1, "dwell": RANDOM_DWELL, "runs": runs}
    for key in ("rms_ee_error", "rms_ee_error_after"):
        fixed = min(metrics[f][key] for f in FIXED)
        values = [r[key] if r["status"] == FINISHED else math.inf for r in runs]
        out[key] = {"min": min(values), "median": float(np.median(values)), "max": max(values),
                    "beat_both_fixed": sum(v < fixed for v in values),
                    "better_than": {label: sum(v < metrics[label][key] for v in values) for label in SWITCHED}}
    return out


def run_probes(plant: PlantConfig, progress: bool = True, jobs: int | None = None) -> dict:
    from arm_runtime import train_classifier as tc

    scen = [s for s, _ in tc.TRAINING] + list(tc.HELD_OUT)
    collected = [tc.collect(s, plant=plant) for s in scen]
    parts = (collected[:len(tc.TRAINING)], collected[len(tc.TRAINING):])
    tasks = [("bundled", tc.config_from(), parts, plant.control_period)]
    tasks += [(f"rls seed {s}", tc.config_from(seed=s), parts, plant.control_period) for s in PROBE_SEEDS]
    tasks += [("backprop seed 0", tc.config_from(algorithm="backprop"), parts, plant.control_period)]
    jobs = jobs or max(1, min(len(tasks), os.cpu_count() or 1))
    results = {}
    with tqdm(total=len(tasks), unit="net", file=sys.stderr, disable=not progress, desc="probes") as bar:
        if jobs == 1:
            for t in tasks:
                r = _probe(t)
                results[r["key"]] = r
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                for r in pool.map(_probe, tasks):
                    results[r["key"]] = r
                    bar.update()
    return {k: results[k] for k, *_ in tasks}


# -- figures ----------------------------------------------------------------------------
def _save(fig, path) -> Path:
    """A 256-colour palette PNG at 100 dpi (line plots lose nothing visible; well under 200 KB)."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    path = Path(path)
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png", metadata={"Software": None})
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path


def _events(ax, log, label=True) -> None:
    power = np.asarray(log.power, dtype=bool)
    off = np.nonzero(~power)[0]
    if off.size:
        ax.axvspan(log.t[off[0]], log.t[off[-1]] + log.period, color="tab:red", alpha=0.15, lw=0,
                   label="power failure" if label else None)
    grasp = np.nonzero(np.diff(np.asarray(log.load, dtype=int)) > 0)[0] + 1
    for k in grasp:
        ax.axvline(log.t[k], color="tab:purple", lw=1.0, label="grasp" if label else None)


def plot_reference(log, path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5))
    grid = fig.add_gridspec(3, 1, left=0.09, right=0.98, bottom=0.07, top=0.9, hspace=0.35)
    units = ("rad", "rad", "m")
    for i, j in enumerate(JOINTS):
        ax = fig.add_subplot(grid[i, 0])
        ax.plot(log.t, log.ref_position[:, i], "k", lw=1.2, label="desired $y_d$")
        ax.plot(log.t, log.position[:, i], color="tab:red", lw=0.9, ls="--", label="measured (classifier-switched)")
        _events(ax, log, label=i == 0)
        for t0, _ in SCHEDULE[1:]:
            ax.axvline(t0, color="gray", lw=0.8, ls=":")
        ax.set_ylabel(f"{j} ({units[i]})")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(loc="upper left", fontsize="small", ncol=4)
    ax.set_xlabel("t (s)")
    fig.suptitle("composite task: reference trajectories (Fig. 3.19 analogue); dotted: 0.4, 2.58, 3.0 s")
    return _save(fig, path)


def plot_error(logs: dict, path) -> Path:
    from matplotlib.figure import Figure
    from matplotlib.transforms import blended_transform_factory

    fig = Figure(figsize=(10, 8))
    grid = fig.add_gridspec(2, 1, left=0.08, right=0.98, bottom=0.07, top=0.86, hspace=0.38)
    full, mag = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0])
    longest = logs["control 1 only"]
    for ax in (full, mag):
        for label, log in logs.items():
            ax.plot(log.t, 1e3 * ee_error(log.position, log.ref_position), lw=1.1 if label in SWITCHED else 0.9,
                    color=COLORS[label], label=label, ls=":" if label == "dissertation's schedule" else "-")
        _events(ax, longest, label=ax is full)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylabel("end-effector error (mm)")
    full.set_yscale("log", nonpositive="mask")
    full.axhline(1e3 * BAND, color="gray", ls="--", lw=0.8, label=f"{1e3 * BAND:g} mm band")
    full.set_title("whole run (log scale)", fontsize="medium")
    t0, t1 = ZOOM
    mag.set_xlim(t0, t1)
    # Scaled to the error outside the power-failure transient (its ~10 mm peak would flatten the rest).
    off = np.nonzero(~np.asarray(longest.power, dtype=bool))[0]
    fail = (longest.t[off[0]], longest.t[off[-1]] + PEAK_WINDOW) if off.size else (math.inf, math.inf)
    inside = np.concatenate([1e3 * ee_error(g.position, g.ref_position)[(g.t >= t0) & (g.t <= t1)
                                                                         & ~((g.t >= fail[0]) & (g.t <= fail[1]))]
                             for g in logs.values()])
    mag.set_ylim(0, 1.25 * float(np.nanmax(inside)))
    mag.set_title(f"magnified, {t0:g}-{t1:g} s, linear (the power-failure peak is off scale)\nticks: switching "
                  "instants (any joint) of the rule-switched (lower row) and classifier-switched (upper row) runs",
                  fontsize="medium")
    tr = blended_transform_factory(mag.transData, mag.transAxes)
    for row, label in enumerate(SWITCHED):
        times = sorted({t for sw in switch_times(logs[label]).values() for t, _ in sw})
        mag.plot(times, [0.91 + 0.05 * row] * len(times), "|", color=COLORS[label], ms=9, mew=1.3, transform=tr)
    mag.set_xlabel("t (s)")
    handles, labels = full.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    fig.legend(unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=4,
               fontsize="small", frameon=False)
    fig.suptitle("composite task: end-effector position error (Figs. 3.20-3.21 analogue)", y=0.99)
    return _save(fig, path)


def plot_switching(logs: dict, path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5))
    grid = fig.add_gridspec(3, 1, left=0.09, right=0.98, bottom=0.08, top=0.87, hspace=0.4)
    ref = logs["rule-switched"]
    t = ref.t[:-1]
    for i, j in enumerate(JOINTS):
        ax = fig.add_subplot(grid[i, 0])
        ax.step(t, schedule_variant(t) + 0.0, where="post", color="lightgray", lw=4,
                label="dissertation's timeline (all joints)")
        ax.step(t, ref.variant[:-1, i] - 0.04, where="post", color=COLORS["rule-switched"], lw=1.2,
                label="rule base")
        c = logs["classifier-switched"]
        ax.step(t, c.variant[:-1, i] + 0.04, where="post", color=COLORS["classifier-switched"], lw=1.2,
                label="classifier")
        _events(ax, ref, label=i == 0)
        ax.set_yticks([1, 2], ["control 1", "control 2"])
        ax.set_ylim(0.7, 2.3)
        ax.set_title(j, fontsize="medium")
        ax.grid(True, axis="x", alpha=0.3)
    ax.set_xlabel("t (s)")
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=5, fontsize="small",
               frameon=False)
    fig.suptitle("composite task: control in force per joint (rule-switched and classifier-switched runs)", y=0.99)
    return _save(fig, path)


# -- outputs ----------------------------------------------------------------------------
def write_decisions(log, path) -> None:
    from arm_graph.experiment import write_decisions_csv

    write_decisions_csv(log, path)


def _md(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _mm(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{1e3 * x:.3f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _lt(x) -> str:
    return "never" if x is None else f"{x:.2f}"


def _kappa(k) -> str:
    return "-" if k is None else f"{k:.2f}"


def _us(s) -> str:
    return f"{1e6 * s:.1f} us"


def _rule_readings_section(result: dict) -> list[str]:
    rows = result.get("rule_readings", [])
    if not rows:
        return []
    ev = result["thresholds"]["evidence"]
    yn = {True: "**yes**", False: "**no**"}
    lines = ["### The rule-switched run under the text's reading and the alternatives", "",
             "Each against control 1 alone and control 2 alone with the same estimator input. The parameter "
             "rule (Table 3.1, \"robustness to discontinuities in model parameters\") is off in the bundled "
             "thresholds because the procedure found it does not help on the training scenarios (summed RMS "
             f"error with it {_mm(ev['summed_rms_ee_error']['on'])} mm, without it "
             f"{_mm(ev['summed_rms_ee_error']['off'])} mm); its row runs it with the thresholds the procedure "
             "computed for it.", "",
             _md(["reading", "RMS ee (mm)", f"RMS after {AFTER:g} s (mm)", "control 1 only", "control 2 only",
                  "beats both (whole)", f"beats both (after {AFTER:g} s)",
                  f"RMS {FAILURE_WINDOW[0]:g}-{FAILURE_WINDOW[1]:g} s (mm): switched / control 1 / control 2",
                  "switch at the failure", "switches (joints 1, 2, 3)"],
                 [[r["label"], _mm(r["metrics"]["rms_ee_error"]), _mm(r["metrics"]["rms_ee_error_after"]),
                   f"{_mm(r['fixed']['control 1 only']['rms_ee_error'])} / "
                   f"{_mm(r['fixed']['control 1 only']['rms_ee_error_after'])}",
                   f"{_mm(r['fixed']['control 2 only']['rms_ee_error'])} / "
                   f"{_mm(r['fixed']['control 2 only']['rms_ee_error_after'])}",
                   yn[r["beats_both_rms_ee_error"]], yn[r["beats_both_rms_ee_error_after"]],
                   f"{_mm(r['metrics']['failure_window'])} / {_mm(r['fixed']['control 1 only']['failure_window'])}"
                   f" / {_mm(r['fixed']['control 2 only']['failure_window'])}",
                   "yes" if r["metrics"]["switched_at_failure"] else "no",
                   ", ".join(str(n) for n in r["metrics"]["switches"])] for r in rows])]
    text = rows[0]
    if not (text["beats_both_rms_ee_error"] and text["beats_both_rms_ee_error_after"]):
        worst = max(text["fixed"][f]["failure_window"] for f in text["fixed"])
        if text["metrics"]["failure_window"] > worst:
            ok = [r["label"] for r in rows[1:] if r["beats_both_rms_ee_error"] and r["beats_both_rms_ee_error_after"]]
            lines += ["**Why it fails under the text's reading** (interpretation; the numbers are measured): the "
                      f"loss is at the power failure - over {FAILURE_WINDOW[0]:g}-{FAILURE_WINDOW[1]:g} s the "
                      f"rule-switched run has {_mm(text['metrics']['failure_window'])} mm RMS against at most "
                      f"{_mm(worst)} mm for either fixed control. Rule 3 switches to control 1 when the power "
                      "fails, and a switch starts the new variant's estimator afresh (F = F(0), `switch_mode` "
                      "inherit: a covariance reset) exactly on the samples where the commanded input it learns "
                      "from was never applied, so it learns the failure as a change of the plant. Where the "
                      "run does not switch at the failure (it was on control 1 already) or the estimator is "
                      "told the applied input, the switched control beats both"
                      + (f" ({'; '.join(ok)})" if ok else "") + ".", ""]
    return lines


def _state_section(result: dict, timing: dict | None) -> list[str]:
    st = result.get("state_classifier")
    if not st:
        return []
    ho, tr = st["held_out"]["overall"], st["training"]["overall"]
    kappa = ho["kappa"]
    goal = kappa is not None and kappa >= st["kappa_goal"]
    m, fixed = st["composite_run"], {f: result["metrics"][f] for f in FIXED}
    beats = {k: all(m[k] < f[k] for f in fixed.values()) for k in ("rms_ee_error", "rms_ee_error_after")}
    lines = ["## Beyond the dissertation: a classifier given the rules' inputs", "",
             f"`rule_supervisor/state_classifier.py`: one MLP {'-'.join(map(str, st['sizes']))} per joint whose "
             f"inputs are the rule base's own state ({', '.join(st['features'])}), kept by the rule base's "
             "fact-keeping step; trained with RLS (seed 0, 20 epochs, lam = 0.99, p0 = 100) on the same training "
             "scenarios' rule-base runs (per joint, bundled thresholds) as the dissertation's net, which is kept "
             "as specified above. Trained afresh by this command (deterministic); not bundled.", "",
             _md(["data", "samples", "agreement", "always control 2", "recall control 1", "kappa"],
                 [[name, v["samples"], _pct(v["agreement"]), _pct(v["always_control_2"]),
                   _pct(v["recall_control_1"]) if v["recall_control_1"] is not None else "-",
                   f"{v['kappa']:.2f}" if v["kappa"] is not None else "-"]
                  for name, v in [("training", tr), ("held-out", ho)]
                  + [(f"`{n}` (held out)", v) for n, v in st["held_out"]["per_scenario"].items()]]),
             f"Goal (issue 10): kappa >= {st['kappa_goal']:g} on the held-out scenarios: "
             + ("**met**" if goal else "**not met**") + f" ({kappa:.2f}; the dissertation's net: "
             f"{result['classifier']['agreement']['held_out']['overall']['kappa']:.2f}).", "",
             f"Closed loop on the composite task (per joint, commanded input): RMS {_mm(m['rms_ee_error'])} mm, "
             f"after {AFTER:g} s {_mm(m['rms_ee_error_after'])} mm; beats both fixed controls: whole run "
             + ("yes" if beats["rms_ee_error"] else "no") + f", after {AFTER:g} s "
             + ("yes" if beats["rms_ee_error_after"] else "no") + ".", ""]
    if timing is not None and "state classifier" in timing:
        t, r = timing["state classifier"]["median"], timing["rules (per joint)"]["median"]
        lines += [f"Decision time per sample (wall time, the replay of the next section): state classifier "
                  f"{_us(t)}, the per-joint rule base {_us(r)}: "
                  + ("no longer than the rule base's (goal met)." if t <= r else
                     f"{t / r:.1f} times the rule base's (goal not met): it keeps the rule base's state and then "
                     "evaluates three nets, where the rule base only walks its priority list."), ""]
    return lines


def report_markdown(result: dict, out: Path, report: Path, timing: dict | None) -> str:
    rel = os.path.relpath(out, report.parent)
    m, doc = result["metrics"], result["classifier"]
    lines = [
        "# Composite task: switched against fixed control, rule base against the NN classifier",
        "",
        "Sec. 3.5.4 and Figs. 3.19-3.21 of the dissertation, measured with this implementation. Generated by "
        "`arm_studies/composite.py`: every number and verdict below is computed from the runs; rerunning the "
        "command regenerates this page and `metrics.json` identically except the decision-time lines (wall "
        "times of this machine, which vary from run to run).",
        "",
        "```",
        COMMAND,
        "```",
        "",
        "## Setup",
        "",
        f"- Scenario `{SCENARIO}` (3.6 s): mismatched start, coupling-rich motion to 2.58 s, grasp of an unknown "
        "5.4 kg load at 2.4 s, effective-inertia-rich motion after 2.58 s, power failure at 3.0 s (4 samples of "
        "zero torque). In-process engine, T = 0.01 s.",
        "- Runs: `mrac1` (control 1 only), `mrac2` (control 2 only), `mrac2` switched by the rule base with one "
        "selection for all joints (the text's reading, Sec. 3.5.4: \"all three joints were required to make the "
        "same selection\"; `selection: common`; thresholds of the bundled `rule_supervisor/config/supervisor.yaml`, "
        "fixed by `arm_fix_thresholds` from the training scenarios alone before this task is run - rerun here: "
        + ("reproduced byte for byte" if result["thresholds"]["reproduced"] else "**not reproduced**")
        + ") and per joint by the classifier (bundled `rule_supervisor/config/classifier.json`, trained on the "
        "per-joint rule base), both starting on control 2. The estimators see the commanded input "
        "(`estimator_input`, the text's reading; the applied input below); torque-driven plant. Probe: the "
        "dissertation's "
        "timeline for this task applied as a fixed schedule, all joints together (control 2 before 0.4 s, "
        "control 1 0.4-2.58 s, control 2 2.58-3.0 s, control 1 from 3.0 s).",
        f"- Metrics: end-effector error |p(y_d) - p(y)|; RMS and max over the whole run and over t >= {AFTER:g} s "
        f"(the mismatched start dominates the first samples: the max of the whole run is the initial error); "
        f"learning time: first instant after which the error stays below {1e3 * BAND:g} mm. *Beats*: lower RMS "
        "end-effector error.",
        f"- Classifier: one MLP {'-'.join(str(s) for s in doc['sizes'])} per joint; inputs: {doc['input_reading']}; "
        f"output: {doc['output']}, threshold {doc['threshold']:g}. Trained by `{doc['command']}` "
        f"({doc['training']['algorithm']}, seed {doc['training']['seed']}, {doc['training']['epochs']} epochs, "
        f"{', '.join(f'{k} = {v}' for k, v in doc['training']['settings'].items())}).",
        "",
        "Training scenarios (one per row of Table 3.1) and held-out scenarios:",
        "",
        _md(["scenario", "Table 3.1 row", "samples", "rule base's control-1 decisions (joints 1, 2, 3)"],
            [[f"`{s['scenario']}`", s["table_3_1"], doc["data"]["samples"]["per_scenario"][s["scenario"]],
              ", ".join(str(n) for n in doc["data"]["teacher_control_1"][s["scenario"]])]
             for s in doc["data"]["training_scenarios"]]
            + [[f"`{s}` (held out)", "-", doc["data"]["samples"]["per_scenario"][s],
                ", ".join(str(n) for n in doc["data"]["teacher_control_1"][s])]
               for s in doc["data"]["held_out_scenarios"]]),
        "## Results",
        "",
        _md(["run", "RMS ee error (mm)", "max ee error (mm)", f"RMS after {AFTER:g} s (mm)",
             f"max after {AFTER:g} s (mm)", f"learning time, {1e3 * BAND:g} mm (s)", "switches (joints 1, 2, 3)",
             "time on control 1 (joints 1, 2, 3)"],
            [[label, _mm(v["rms_ee_error"]), _mm(v["max_ee_error"]), _mm(v["rms_ee_error_after"]),
              _mm(v["max_ee_error_after"]), _lt(v["learning_time"]), ", ".join(str(n) for n in v["switches"]),
              ", ".join(f"{100 * f:.0f} %" for f in v["control_1_fraction"])]
             + ([] if v["status"] == FINISHED else [v["status"]]) for label, v in m.items()]),
        "### Verdicts: does the switched control beat both fixed controls?",
        "",
        _md(["run", "window", "RMS ee error (mm)", "control 1 only", "control 2 only", "beats both"],
            [[v["run"], v["window"], _mm(v["rms_ee_error"]), _mm(v["fixed"]["control 1 only"]),
              _mm(v["fixed"]["control 2 only"]),
              "**yes**" if v["beats_both"] else ("**no** (beats " + (", ".join(v["beats"]) or "neither") + ")")]
             for v in result["verdicts"]]),
    ]
    lts = [v["learning_time"] for v in m.values()]
    fail_t = result.get("power_failure_time")
    if fail_t is not None and all(lt is not None and lt > fail_t for lt in lts):
        lines += [f"Every run's learning time is set by the power failure at {fail_t:g} s (every run is above the "
                  f"{1e3 * BAND:g} mm band after it), so it does not tell the runs apart.", ""]
    lines += _rule_readings_section(result)
    claim = {(v["run"], v["window"]): v["beats_both"] for v in result["verdicts"]}
    for label in SWITCHED:
        whole, after = claim[(label, "whole run")], claim[(label, f"after {AFTER:g} s")]
        both = "over the whole run and after the start" if whole and after else (
            "over the whole run only" if whole else ("after the start only" if after else "in neither window"))
        lines.append(f"- The dissertation's claim (switched control beats control 1 alone and control 2 alone) "
                     f"for the **{label}** run: {'holds ' + both if whole or after else 'does not hold'}.")
    lines.append("")
    # agreement
    a = doc["agreement"]
    rows = []
    for which in ("training", "held_out"):
        for scope, stats in [("overall", a[which]["overall"])] + list(a[which]["per_joint"].items()):
            rows.append([which.replace("_", "-"), scope, stats["samples"], _pct(stats["agreement"]),
                         _pct(stats["always_control_2"]), _pct(stats["recall_control_1"]),
                         _pct(stats["recall_control_2"]), "-" if stats["kappa"] is None else f"{stats['kappa']:.2f}"])
    lines += [
        "## Agreement of the classifier with the rule base",
        "",
        "Teacher forced (the samples of the rule-base runs; from the weights file's provenance). *always control "
        "2*: the agreement of a unit that never switches (the majority class); recall: the share of the rule "
        "base's control-1 (control-2) decisions the net reproduces; kappa: Cohen's kappa, 0 = no better than "
        "chance at these class frequencies.",
        "",
        _md(["data", "joint", "samples", "agreement", "always control 2", "recall control 1", "recall control 2",
             "kappa"], rows),
        "Per scenario (all joints):",
        "",
        _md(["scenario", "set", "agreement", "always control 2", "recall control 1", "kappa"],
            [[f"`{s}`", which.replace("_", "-"), _pct(v["overall"]["agreement"]),
              _pct(v["overall"]["always_control_2"]), _pct(v["overall"]["recall_control_1"]),
              "-" if v["overall"]["kappa"] is None else f"{v['overall']['kappa']:.2f}"]
             for which in ("training", "held_out") for s, v in a[which]["per_scenario"].items()]),
    ]
    cl, sv = result["closed_loop"], result["same_variant"]
    lines += [
        f"Closed loop on the composite task: on the classifier-switched run the rule base, observing the same "
        f"samples and diagnostics (its decisions not applied; the run is bit-identical to the plain classifier "
        f"run: {'checked' if result['shadow_is_plain'] else '**NOT identical**'}), takes the classifier's "
        f"decision on {_pct(cl['overall'])} of the joint-samples ("
        + ", ".join(f"{j} {_pct(v)}" for j, v in cl["per_joint"].items())
        + f"); control-1 decisions: rule base {', '.join(map(str, cl['rules_control_1']))}, classifier "
        f"{', '.join(map(str, cl['classifier_control_1']))} (joints 1, 2, 3). The rules-switched and "
        f"classifier-switched runs use the same control on {_pct(sv['overall'])} of the joint-samples ("
        + ", ".join(f"{j} {_pct(v)}" for j, v in sv["per_joint"].items()) + ").",
        "",
        f"The dissertation's timeline is matched on {_pct(result['timeline_match']['rule-switched'])} of the "
        f"joint-samples by the rule base and on {_pct(result['timeline_match']['classifier-switched'])} by the "
        "classifier.",
        "",
        "Why the agreement is limited: the rule base has memory, the net has none. Of the rule base's decisions "
        "on the training runs, "
        f"{_pct(result['memory_share'])} were taken by Rule 1 (hold the control switched on less than m_1 "
        "samples ago) or inside a window of Rule 2, Rule 3 or the load rule, which depend on what happened "
        "up to 18 samples earlier (a power failure of 4 samples is followed by 12 samples of control 1 with "
        "the power input back at 1); Rule 4 reads the controller's s(k) and s(k - m_4), which are not among "
        "the 11 inputs. The inputs identify a sample by where the reference is, which generalizes to a new "
        "motion only as far as the new motion resembles the training motions.",
        "",
    ]
    lines += _state_section(result, timing)
    if timing is not None:
        r, c = timing["rules"], timing["classifier"]
        p = timing.get("classifier (Mlp.forward per net)")
        ratio = c["median"] / r["median"]
        lines += [
            "## Decision time per sample (wall time: varies from run to run and machine to machine)",
            "",
            f"Each unit's `decide` (all three joints) on the {r['samples']} recorded samples of the rules run, "
            f"{r['repeats']} repetitions after a warm-up, `time.perf_counter` around every call; median over "
            "repetitions of the mean per sample (min - max in brackets):",
            "",
            f"- rule base: {_us(r['median'])} ({_us(r['min'])} - {_us(r['max'])})",
            f"- classifier: {_us(c['median'])} ({_us(c['min'])} - {_us(c['max'])})",
        ]
        if p is not None:
            lines.append(f"- classifier evaluated net by net with `Mlp.forward` (reference): {_us(p['median'])}")
        lines += [
            "",
            f"The classifier takes {ratio:.2f} times the rule base's time per sample: "
            + ("it decides faster, as the dissertation claims." if ratio < 1 else
               "in this implementation (numpy on one CPU core against a rule base in plain Python) it does not "
               "decide faster. The dissertation argues from the net's parallel processing and from its recall "
               "time being almost independent of the number of patterns stored, neither of which a sequential "
               "evaluation of 3 x 393 weights and biases benefits from."),
            "",
        ]
    rnd = result.get("random_switching")
    if rnd:
        n = len(rnd["runs"])
        w, l = rnd["rms_ee_error"], rnd["rms_ee_error_after"]
        lines += [
            "## Null model: switching at random",
            "",
            f"A unit that looks at nothing: every {rnd['dwell']} samples (m_1) each joint draws control 1 with "
            f"probability {rnd['p1']:g}, else control 2 (seeds {RANDOM_SEEDS[0]}-{RANDOM_SEEDS[-1]}). RMS "
            f"end-effector error over the {n} runs (min / median / max, mm): whole run {_mm(w['min'])} / "
            f"{_mm(w['median'])} / {_mm(w['max'])}, after {AFTER:g} s {_mm(l['min'])} / {_mm(l['median'])} / "
            f"{_mm(l['max'])}. Random switching beats both fixed controls in {w['beat_both_fixed']} of {n} runs "
            f"(whole run) and {l['beat_both_fixed']} of {n} (after {AFTER:g} s); it is better than the "
            f"rule-switched run in {w['better_than']['rule-switched']} (whole) / "
            f"{l['better_than']['rule-switched']} (after {AFTER:g} s) of {n} runs and better than the "
            f"classifier-switched run in {w['better_than']['classifier-switched']} / "
            f"{l['better_than']['classifier-switched']} of {n}.",
            "",
        ]
        if w["beat_both_fixed"] > n // 2:
            lines += [
                "So in this implementation beating both fixed controls does not show that the decisions are "
                "right: most switching helps, because a switch restarts the new variant's estimator with its "
                "initial gain (a covariance reset; see `nn_controllers/mrac.py`, *Variant switching*). What "
                "the decisions add is the difference to the random runs.",
                "",
            ]
    probes = result.get("probes")
    if probes:
        lines += ["## Probes: other seeds and back-propagation", "",
                  "Nets trained by the default command at other seeds and with back-propagation, on the same data "
                  "set, each measured as the bundled one (never used for a verdict above).", ""]
        b = probes.get("bundled")
        if b is not None:
            lines += [f"- Regenerating the bundled weights with `{b['command']}` reproduces "
                      f"`rule_supervisor/config/classifier.json` byte for byte: "
                      f"**{'yes' if b['identical'] else 'NO'}**.", ""]
        rows = [["bundled (rls seed 0)", _pct(a["training"]["overall"]["agreement"]),
                 _pct(a["held_out"]["overall"]["agreement"]), _kappa(a["held_out"]["overall"]["kappa"]),
                 _pct(a["held_out"]["overall"]["recall_control_1"]),
                 _pct(a["held_out"]["per_scenario"][SCENARIO]["overall"]["agreement"]),
                 _mm(m["classifier-switched"]["rms_ee_error"]), _mm(m["classifier-switched"]["rms_ee_error_after"]),
                 "yes" if claim[("classifier-switched", "whole run")] else "no",
                 "yes" if claim[("classifier-switched", f"after {AFTER:g} s")] else "no"]]
        fixed_whole = min(m[f]["rms_ee_error"] for f in FIXED)
        fixed_after = min(m[f]["rms_ee_error_after"] for f in FIXED)
        for key, pr in probes.items():
            if key == "bundled":
                continue
            pm, pa = pr["metrics"], pr["agreement"]
            rows.append([f"`{pr['command']}`", _pct(pa["training"]["overall"]), _pct(pa["held_out"]["overall"]),
                         _kappa(pa["held_out"]["kappa"]), _pct(pa["held_out"]["recall_control_1"]),
                         _pct(pa["held_out"]["composite"]), _mm(pm["rms_ee_error"]), _mm(pm["rms_ee_error_after"]),
                         "yes" if pm["rms_ee_error"] < fixed_whole else "no",
                         "yes" if pm["rms_ee_error_after"] < fixed_after else "no"])
        lines += [_md(["net", "agreement, training", "agreement, held-out", "kappa, held-out",
                       "recall control 1, held-out", "agreement, composite",
                       "classifier-switched RMS (mm)", f"RMS after {AFTER:g} s (mm)", "beats both (whole)",
                       f"beats both (after {AFTER:g} s)"], rows)]
    lines += ["## Figures", "",
              f"![reference]({rel}/reference.png)", "",
              "*Fig. 3.19 analogue*: desired trajectories of the three joints (black) and the classifier-switched "
              "run (dashed); red shading: power failure; purple line: grasp; dotted: the instants of the "
              "dissertation's timeline.", "",
              f"![error]({rel}/error.png)", "",
              "*Figs. 3.20-3.21 analogue*: end-effector error of every run, whole run (log scale) and magnified "
              f"({ZOOM[0]:g}-{ZOOM[1]:g} s, linear), with the switching instants of both supervised runs.", "",
              f"![switching]({rel}/switching.png)", "",
              "*Switching timeline*: the control in force per joint under the rule base and under the classifier, "
              "over the dissertation's timeline (gray).", ""]
    return "\n".join(lines).rstrip() + "\n"


def _failure_time(log):
    off = np.nonzero(~np.asarray(log.power, dtype=bool))[0]
    return float(log.t[off[0]]) if off.size else None


def memory_share(doc: dict) -> float:
    """Share of the training decisions taken by a rule that depends on the past (Rule 1, windows)."""
    total = memo = 0
    for s in (x["scenario"] for x in doc["data"]["training_scenarios"]):
        for rule, n in doc["data"]["teacher_sources"][s].items():
            total += n
            if rule in ("rule 1", "rule 2", "rule 3", "load", "parameters"):
                memo += n
    return memo / total if total else float("nan")


def compute(plant: PlantConfig, weights=None, progress: bool = True, probes: bool = True,
            jobs: int | None = None) -> dict:
    # First the thresholds, from the training scenarios alone; then the composite task.
    check = threshold_check()
    doc = load_document(weights)
    cls = ClassifierSupervisor.from_document(doc, JOINTS, period=plant.control_period)
    runs = run_all(cls, plant, progress)
    logs = runs["logs"]
    metrics = {label: metrics_of(log) for label, log in logs.items()}
    result = {
        "command": COMMAND,
        "weights": str(Path(weights)) if weights else "bundled rule_supervisor/config/classifier.json",
        "metrics": metrics,
        "verdicts": verdicts(metrics),
        "switch_times": {label: switch_times(logs[label]) for label in SWITCHED},
        "closed_loop": closed_loop_agreement(logs["classifier-switched"], runs["shadow"]),
        "shadow_is_plain": runs["shadow_is_plain"],
        "same_variant": same_variant(logs["rule-switched"], logs["classifier-switched"]),
        "timeline_match": {label: float(np.mean(logs[label].variant[:-1]
                                                == schedule_variant(logs[label].t[:-1])[:, None]))
                           for label in SWITCHED},
        "memory_share": memory_share(doc),
        "thresholds": check,
        "rule_readings": rule_readings(plant, check["evidence"]["candidate_parameter_thresholds"], progress),
        "power_failure_time": _failure_time(logs["control 1 only"]),
        "classifier": {k: doc[k] for k in ("command", "sizes", "inputs", "input_reading", "threshold", "output",
                                           "data", "agreement")}
        | {"training": {k: doc["training"][k] for k in ("algorithm", "seed", "epochs", "settings")}},
    }
    state = state_classifier_study(plant, progress)
    result["state_classifier"] = state["result"]
    if probes:
        result["random_switching"] = random_probe(plant, metrics, progress)
        result["probes"] = run_probes(plant, progress, jobs)
    return {"result": result, "logs": logs, "classifier": cls, "replay": runs["replay"], "state_nets": state["nets"]}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The composite task of Sec. 3.5.4 (Figs. 3.19-3.21): "
                                "fixed, rule-switched and classifier-switched control; agreement and decision time.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the figures and metrics.json")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--weights", type=Path, metavar="FILE", help="classifier weights (default: the bundled file)")
    p.add_argument("--timing-repeats", type=int, default=TIMING_REPEATS, metavar="N",
                   help="repetitions of the decision-time replay (0: no timing; default %(default)s)")
    p.add_argument("--no-probes", action="store_true", help="skip the other-seed / back-propagation probes")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes of the probes")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    plant = PlantConfig().validate()
    try:
        out = compute(plant, args.weights, progress=not args.quiet, probes=not args.no_probes, jobs=args.jobs)
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    result, logs = out["result"], out["logs"]
    timing = None
    if args.timing_repeats > 0:
        rules = rules_unit(plant.control_period)
        units = {"rules": rules, "classifier": out["classifier"], "classifier (Mlp.forward per net)":
                 _PerNet(out["classifier"]),
                 "rules (per joint)": build_supervisor("rules", JOINTS, plant.control_period),
                 "state classifier": sc_mod.StateClassifierSupervisor(
                     build_supervisor("rules", JOINTS, plant.control_period), out["state_nets"])}
        timing = time_decisions(units, out["replay"], args.timing_repeats)
    folder = args.out
    folder.mkdir(parents=True, exist_ok=True)
    plot_reference(logs["classifier-switched"], folder / "reference.png")
    plot_error(logs, folder / "error.png")
    plot_switching(logs, folder / "switching.png")
    write_decisions(logs["rule-switched"], folder / "decisions_rules.csv")
    write_decisions(logs["classifier-switched"], folder / "decisions_classifier.csv")
    (folder / "metrics.json").write_text(json.dumps(finite(result), indent=1, allow_nan=False) + "\n")
    if args.report is not None:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(report_markdown(result, folder, args.report, timing))
    if not args.quiet:
        for label, v in result["metrics"].items():
            print(f"{label:25s} RMS {_mm(v['rms_ee_error'])} mm, after {AFTER:g} s {_mm(v['rms_ee_error_after'])} mm, "
                  f"max {_mm(v['max_ee_error'])} mm, learning time {_lt(v['learning_time'])} s, "
                  f"switches {v['switches']}")
        for v in result["verdicts"]:
            print(f"{v['run']} beats both fixed controls ({v['window']}): {v['beats_both']}")
        if timing:
            for name, t in timing.items():
                print(f"decision time per sample, {name}: {_us(t['median'])} (wall time; varies)")
        print(f"{PROG}: done in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0 if all(v["status"] == FINISHED for v in result["metrics"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
