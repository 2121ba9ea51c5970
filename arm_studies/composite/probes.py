"""Probes of the composite task: switching at random (the null model, the verdict's baseline), and, never a
verdict's input, the state classifier (beyond the dissertation), classifiers trained at other seeds and with
back-propagation, and the decision-time replay (wall times)."""
from __future__ import annotations

import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from arm_runtime.engine import build_controllers, run_closed_loop
from arm_runtime.train_classifier import HELD_OUT, TRAINING, agreement_stats
from rule_supervisor import state_classifier as sc_mod
from rule_supervisor.base import Decision, Supervisor
from rule_supervisor.classifier import ClassifierSupervisor, default_weights_file, features
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import load_scenario

from .claims import SWITCHED, windows
from .readings import LEDGER
from .runs import JOINTS, PROG, Replay, classifier_unit, metrics_of, mrac_overrides, random_baseline, rules_unit, run


def state_classifier_study(plant: PlantConfig, progress: bool = True, ledger=LEDGER) -> dict:
    """Beyond the dissertation (:mod:`rule_supervisor.state_classifier`): nets given the rules'
    state, trained on the training scenarios' rule-base runs, measured teacher forced on the
    held-out scenarios and closed loop on the composite task. Returns the numbers and the nets."""
    period, teacher = plant.control_period, ledger.value("teacher_selection")
    data = {}
    names = [n for n, _ in TRAINING] + list(HELD_OUT)
    for name in tqdm(names, unit="run", file=sys.stderr, disable=not progress, desc=f"{PROG} state classifier"):
        unit = sc_mod.FeatureTeacher(rules_unit(period, teacher), rules_unit(period, teacher))
        run_closed_loop(load_scenario(name), build_controllers("mrac2", JOINTS, period, None, mrac_overrides(ledger)),
                        plant, supervisor=unit)
        data[name] = (np.array(unit.x), np.array(unit.y))
    train_names = [n for n, _ in TRAINING]
    X = np.concatenate([data[n][0] for n in train_names])
    Y = np.concatenate([data[n][1] for n in train_names])
    nets = sc_mod.train(X, Y, JOINTS)
    out = {"sizes": list(sc_mod.SIZES), "features": list(sc_mod.FEATURES),
           "kappa_goal": ledger.value("state_kappa_goal")}
    for key, group in (("training", train_names), ("held_out", list(HELD_OUT))):
        Xg = np.concatenate([data[n][0] for n in group])
        Yg = np.concatenate([data[n][1] for n in group])
        pred = sc_mod.classify(nets, Xg, JOINTS)
        out[key] = {"overall": agreement_stats(pred, Yg),
                    "per_scenario": {n: agreement_stats(sc_mod.classify(nets, data[n][0], JOINTS), data[n][1])
                                     for n in group}}
    unit = sc_mod.StateClassifierSupervisor(rules_unit(period, teacher), nets)
    out["composite_run"] = metrics_of(run("mrac2", unit, plant=plant, ledger=ledger), ledger)
    return {"result": out, "nets": nets}


def random_probe(plant: PlantConfig, metrics: dict, ledger=LEDGER) -> dict:
    """The null model (:class:`RandomSwitching`) at the ledger's seeds, the text's readings: the verdict's
    baseline (the median run), and does switching at random beat both fixed controls too?"""
    r = ledger.value("random")
    base = random_baseline(plant, mrac_overrides(ledger), ledger)
    runs = base["runs"]
    out = {"p1": r["p1"], "dwell": r["dwell"], "runs": runs, "median": base["median"]}
    margin = ledger.value("margin")
    for key, _ in windows(ledger):
        fixed = min(metrics[f][key] for f in ledger.value("fixed"))
        values = [x[key] if x["status"] == FINISHED else math.inf for x in runs]
        out[key] = {"min": min(values), "median": float(np.median(values)), "max": max(values),
                    "beat_both_fixed": sum(v < fixed - margin for v in values),
                    "better_than": {label: sum(v < metrics[label][key] for v in values) for label in SWITCHED}}
    return out


def _probe(task):
    """One probe, in a worker process: train with ``config`` and measure it."""
    from arm_runtime import train_classifier as tc

    key, config, parts, plant, ledger = task
    doc = tc.build_document(config, progress=False, parts=parts)
    out = {"key": key, "config": config, "command": doc["command"]}
    if key == "bundled":
        out["identical"] = tc.render(doc) == default_weights_file().read_text()
        return out
    cls = classifier_unit(doc, plant.control_period, ledger.value("classifier_selection"))
    out["metrics"] = metrics_of(run("mrac2", cls, plant=plant, ledger=ledger), ledger)
    scenario = ledger.value("scenario")
    out["agreement"] = {w: {"overall": doc["agreement"][w]["overall"]["agreement"],
                            "kappa": doc["agreement"][w]["overall"]["kappa"],
                            "per_joint": {j: doc["agreement"][w]["per_joint"][j]["agreement"] for j in JOINTS},
                            "recall_control_1": doc["agreement"][w]["overall"]["recall_control_1"],
                            "composite": (doc["agreement"][w]["per_scenario"].get(scenario, {})
                                          .get("overall", {}).get("agreement"))}
                        for w in ("training", "held_out")}
    out["final_mse"] = {j: doc["training"]["per_joint"][j]["mse_curve"][-1] for j in JOINTS}
    return out


def run_probes(plant: PlantConfig, progress: bool = True, jobs: int | None = None, ledger=LEDGER) -> dict:
    """The bundled weights regenerated (compared byte for byte) and the ``classifier_probes``."""
    from arm_runtime import train_classifier as tc

    scen = [s for s, _ in tc.TRAINING] + list(tc.HELD_OUT)
    collected = [tc.collect(s, plant=plant) for s in scen]
    parts = (collected[:len(tc.TRAINING)], collected[len(tc.TRAINING):])
    tasks = [("bundled", tc.config_from(actuator=plant.actuator), parts, plant, ledger)]
    tasks += [(key, tc.config_from(**dict(kw, actuator=plant.actuator)), parts, plant, ledger)
              for key, kw in ledger.value("classifier_probes").items()]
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


class PerNet(Supervisor):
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


def time_decisions(units: dict, replay: Replay, repeats: int) -> dict:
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


def timing(out: dict, plant: PlantConfig, repeats: int, ledger=LEDGER) -> dict:
    """Every unit's decision time on the rules run's recorded samples."""
    period = plant.control_period
    teacher = ledger.value("teacher_selection")
    units = {"rules": rules_unit(period, ledger.value("selection")), "classifier": out["classifier"],
             "classifier (Mlp.forward per net)": PerNet(out["classifier"]),
             "rules (per joint)": rules_unit(period, teacher),
             "state classifier": sc_mod.StateClassifierSupervisor(rules_unit(period, teacher), out["state_nets"])}
    return time_decisions(units, out["replay"], repeats)
