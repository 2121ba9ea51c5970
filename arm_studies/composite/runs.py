"""The runs of the composite task, every setting from the ledger: the in-process engine's closed loop (the
loop the ROS graph runs) under each fixed control, the classifier, the rule base and the text's schedule;
switching at random (the null model of the verdict); the switched runs under the alternative readings; the
agreement of the classifier with the rule base."""
from __future__ import annotations

import json
import sys

import numpy as np
from tqdm import tqdm

from arm_runtime import thresholds as threshold_procedure
from arm_runtime.engine import ParameterChange, build_controllers, run_closed_loop
from rule_supervisor.base import Decision, Supervisor
from rule_supervisor.classifier import ClassifierSupervisor
from rule_supervisor.registry import build_supervisor, default_params_file
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.metrics import ee_error, tracking_metrics
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import load_scenario

from .claims import beats, beats_word, windows
from .readings import LEDGER

PROG = "python -m arm_studies.composite"
JOINTS = ARM_JOINTS


def plant_of(ledger=LEDGER, actuator: str | None = None) -> PlantConfig:
    """The plant of the ledger's period and actuator (``actuator``: another reading's)."""
    return PlantConfig(control_period=ledger.value("period"),
                       actuator=ledger.value("actuator") if actuator is None else actuator).validate()


def mrac_overrides(ledger=LEDGER, changes: dict | None = None) -> dict:
    """The MRAC parameters of a reading (``changes`` on top of the ledger's text readings): the DC motor
    settings on that plant, the dither, the estimator input."""
    get = lambda name: (changes or {}).get(name, ledger.value(name))   # noqa: E731 - the reading or the text's
    out = dict(ledger.value("motor_mrac")) if get("actuator") == "dc_motor" else {}
    out["dither"] = bool(get("dither"))
    out["estimator_input"] = get("estimator_input")
    return out


def classifier_unit(doc: dict, period: float, selection: str) -> ClassifierSupervisor:
    """The classifier of the weights document ``doc``, with ``selection`` (``common``, ``per_joint``)."""
    return ClassifierSupervisor.from_document(doc, JOINTS, period=period, selection=selection)


def rules_unit(period: float, selection: str, **overrides) -> Supervisor:
    """The bundled rule base with ``selection`` (``common``, ``per_joint``; ``overrides`` on top)."""
    return build_supervisor("rules", JOINTS, period, overrides=dict({"selection": selection}, **overrides))


class Shadow(Supervisor):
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


class Replay(Supervisor):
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
    """Null model: every ``dwell`` samples each joint draws control 1 with probability ``p1``, else
    control 2, from ``numpy.random.default_rng(seed)``; it looks at nothing."""

    name = "random"

    def __init__(self, seed: int, p1: float, dwell: int):
        self.seed, self.p1, self.dwell = seed, p1, dwell
        self.rng, self.current = None, None

    def reset(self, obs, variants):
        self.rng = np.random.default_rng(self.seed)
        self.current = [int(variants[j]) for j in JOINTS]

    def decide(self, obs, diagnostics):
        if (obs.k + 1) % self.dwell == 0:
            self.current = [1 if u < self.p1 else 2 for u in self.rng.random(len(JOINTS))]
        return [Decision(j, v, "random") for j, v in zip(JOINTS, self.current)]


def schedule_changes(period: float, ledger=LEDGER) -> tuple[ParameterChange, ...]:
    """The text's timeline (``schedule``) as variant changes of every joint."""
    return tuple(ParameterChange(int(round(t / period)), j, {"variant": v})
                 for t, v in ledger.value("schedule")[1:] for j in JOINTS)


def schedule_variant(t: np.ndarray, ledger=LEDGER) -> np.ndarray:
    out = np.zeros(len(t), dtype=int)
    for t0, v in ledger.value("schedule"):
        out[t >= t0 - 1e-9] = v
    return out


def run(controller: str, supervisor=None, changes=(), plant: PlantConfig | None = None, overrides=None,
        ledger=LEDGER):
    """One run of the task; ``overrides``: the MRAC parameters (None: the text's readings')."""
    plant = (plant or plant_of(ledger)).validate()
    overrides = mrac_overrides(ledger) if overrides is None else overrides
    return run_closed_loop(load_scenario(ledger.value("scenario")),
                           build_controllers(controller, JOINTS, plant.control_period, None, overrides),
                           plant, changes=tuple(changes), supervisor=supervisor)


def metrics_of(log, ledger=LEDGER) -> dict:
    """RMS / max end-effector error over the run and after ``after``, learning time, switching."""
    whole = tracking_metrics(log.t, log.position, log.ref_position, log.saturations, ledger.value("band"))
    late = log.t >= ledger.value("after") - 1e-9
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


def run_all(classifier: ClassifierSupervisor, plant: PlantConfig, progress: bool = True, ledger=LEDGER) -> dict:
    """Every run of the table; the classifier run (``classifier``: in the ledger's selection) with the
    (teacher's) rule base shadowing it."""
    logs, extra = {}, {}
    runs, period = ledger.value("runs"), plant.control_period
    with tqdm(total=len(runs) + 1, unit="run", file=sys.stderr, disable=not progress, desc=PROG) as bar:
        for label, controller, unit in runs:
            bar.set_postfix_str(label)
            if unit is None:
                logs[label] = run(controller, plant=plant, ledger=ledger)
            elif unit == "schedule":
                logs[label] = run(controller, changes=schedule_changes(period, ledger), plant=plant, ledger=ledger)
            elif unit == "rules":
                replay = Replay(rules_unit(period, ledger.value("selection"), rule_2=ledger.value("rule_2")))
                logs[label] = run(controller, replay, plant=plant, ledger=ledger)
                extra["replay"] = replay
            else:
                shadow = Shadow(classifier, rules_unit(period, ledger.value("teacher_selection")))
                logs[label] = run(controller, shadow, plant=plant, ledger=ledger)
                extra["shadow"] = shadow.observed
            bar.update()
        bar.set_postfix_str("classifier (no shadow)")
        plain = run("mrac2", classifier, plant=plant, ledger=ledger)
        bar.update()
    c = logs["classifier-switched"]
    extra["shadow_is_plain"] = (plain.position.tobytes() == c.position.tobytes()
                                and plain.variant.tobytes() == c.variant.tobytes() and plain.decisions == c.decisions)
    return {"logs": logs, **extra}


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


def memory_share(doc: dict, ledger=LEDGER) -> float:
    """Share of the training decisions taken by a rule that depends on the past (``memory_rules``)."""
    total = memo = 0
    rules = ledger.value("memory_rules")
    for s in (x["scenario"] for x in doc["data"]["training_scenarios"]):
        for rule, n in doc["data"]["teacher_sources"][s].items():
            total += n
            if rule in rules:
                memo += n
    return memo / total if total else float("nan")


def reading_setup(changes: dict, candidate: dict, ledger=LEDGER):
    """(supervisor overrides, MRAC overrides, plant, rule selection, classifier selection) of one reading."""
    get = lambda name: changes.get(name, ledger.value(name))      # noqa: E731 - the reading or the text's
    sup = {}
    if get("rule_2") == "literal":
        sup.update({"rule_2": "sign_change"}, **{f"{j}.acc_jump": 0.0 for j in JOINTS})
    else:
        sup["rule_2"] = get("rule_2")
    if get("parameter_rule"):
        sup.update({f"{j}.{k}": v for j, c in candidate.items() for k, v in c.items()})
    return (sup, mrac_overrides(ledger, changes), plant_of(ledger, get("actuator")), get("selection"),
            get("classifier_selection"))


def _failure(log, ledger) -> tuple[float, bool]:
    """RMS end-effector error over ``failure_window``, and whether the variant changes at the failure."""
    (t0, t1), n = ledger.value("failure_window"), ledger.value("failure_switch")
    e = ee_error(log.position, log.ref_position)
    mask = (log.t >= t0 - 1e-9) & (log.t < t1 - 1e-9)
    k = int(round(t0 / log.period))
    return float(np.sqrt(np.mean(e[mask] ** 2))), bool((log.variant[k:k + n] != log.variant[k - 1]).any())


def random_baseline(plant: PlantConfig, overrides: dict, ledger=LEDGER) -> dict:
    """The null model (:class:`RandomSwitching`) at the ledger's seeds, with these settings: every
    run's metrics, and per window the median RMS (the verdict's baseline)."""
    r = ledger.value("random")
    runs = [{"seed": seed, **metrics_of(run("mrac2", RandomSwitching(seed, r["p1"], r["dwell"]), plant=plant,
                                            overrides=overrides, ledger=ledger), ledger)} for seed in r["seeds"]]
    median = {key: float(np.median([x[key] if x["status"] == "finished" else np.inf for x in runs]))
              for key, _ in windows(ledger)}
    return {"runs": runs, "median": median}


def readings(kind: str, candidate: dict, doc: dict, progress: bool = True, ledger=LEDGER) -> list[dict]:
    """The ``kind`` (``rules`` or ``classifier``) switched run under the text's reading and the alternatives
    (``rule_readings``, ``classifier_readings``), each against the fixed controls and the random-switching
    median with the same plant and MRAC settings (thresholds as fixed from the training scenarios)."""
    table, margin = ledger.value(f"{'rule' if kind == 'rules' else 'classifier'}_readings"), ledger.value("margin")
    setups = [(label, *reading_setup(changes, candidate, ledger)) for label, changes in table]
    baselines, out = {}, []
    with tqdm(total=len(table), unit="reading", file=sys.stderr, disable=not progress,
              desc=f"{PROG} {kind} readings") as bar:
        for label, sup, ctrl, pl, selection, cls_selection in setups:
            key = json.dumps([ctrl, pl.actuator], sort_keys=True)
            if key not in baselines:
                fixed = {}
                for name, c in (("control 1 only", "mrac1"), ("control 2 only", "mrac2")):
                    log = run(c, plant=pl, overrides=ctrl, ledger=ledger)
                    fixed[name] = dict(metrics_of(log, ledger), failure_window=_failure(log, ledger)[0])
                baselines[key] = {"fixed": fixed, "random": random_baseline(pl, ctrl, ledger)["median"]}
            if kind == "rules":
                unit = rules_unit(pl.control_period, selection, **sup)
            else:
                unit = classifier_unit(doc, pl.control_period, cls_selection)
            log = run("mrac2", unit, plant=pl, overrides=ctrl, ledger=ledger)
            window, switched = _failure(log, ledger)
            m = dict(metrics_of(log, ledger), failure_window=window, switched_at_failure=switched)
            bar.update()
            base = baselines[key]
            row = {"label": label, "metrics": m, "fixed": base["fixed"], "random": base["random"]}
            for k, _ in windows(ledger):
                against = {f: v[k] for f, v in base["fixed"].items()}
                value = m[k] if m["status"] == "finished" else np.inf
                row[f"verdict_{k}"] = beats_word(value, against, base["random"][k], ledger)
                row[f"beats_both_{k}"] = len(beats(value, against, margin)) == len(against)
            out.append(row)
    return out
