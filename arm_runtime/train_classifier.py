"""``arm_train_classifier``: the data set from the rule base, the classifier's training, its weights file.

::

    arm_train_classifier [--seed N] [--epochs N] [--algorithm rls|backprop] [--actuator dc_motor|torque]
                         [--thresholds FILE] [--out FILE] [--check]

regenerates, deterministically, the data set and the weights of the NN
classifier (:mod:`rule_supervisor.classifier`) and writes
``rule_supervisor/config/classifier.json`` (``--out`` elsewhere). Running it
twice gives the same file byte for byte: no timestamps or wall times are
written, every float goes through ``json`` (``repr``, which round-trips
float64). ``--check`` regenerates in memory and exits 1 if the result differs
from the file (0 if identical), so the committed weights are shown to come from
the documented command.

Data set (Sec. 3.5.4: "several representative trajectories ... designed to
represent the cases listed in Table 1 ... presented both to the neural network
and to the RBDMU"). Each training scenario is run in-process under the
decentralized MRAC starting on control 2 (``mrac2``) on the text's plant (the
DC motors, armature voltages, MRAC with
:data:`nn_controllers.mrac.DC_MOTOR_SETTINGS`, as the Chapter 3 report and
the thresholds; ``--actuator torque``: the torque-driven plant, the
alternative reading, best with the thresholds ``arm_fix_thresholds
--actuator torque`` writes, ``--thresholds``), supervised by the rule base
with its bundled parameters (``config/supervisor.yaml``, per joint); on every sample
k the 11 inputs of :func:`rule_supervisor.classifier.features` are recorded
with the rule base's decision for each joint (1 or 2, the variant of k+1),
which is the teacher signal of that joint's net. :data:`TRAINING` gives the
scenario chosen for each row of Table 3.1; :data:`HELD_OUT` scenarios are never
trained on and only measure the agreement on new motions (composite, the 3.6 s
task of Figs. 3.19-3.21, among them).

Training. One net 11-11-20-1 per joint, initial weights ``Mlp.create(SIZES,
seed)`` (the same for every joint), inputs scaled to [-1, 1] by an
:class:`InputScaler` fitted on the whole training set (shared by the three
nets, stored with each), targets 1 / 2, on-line over ``--epochs`` epochs with
the samples reshuffled every epoch from ``seed``: per-neuron RLS (3.34)-(3.36)
(``rls``, the dissertation's; forgetting ``lam``, ``P(0) = p0 I``, trace of P
bounded by its initial value) or back-propagation (3.23) (``backprop``,
step ``lr``), both from :mod:`arm_networks.training`. Defaults
(:data:`DEFAULTS`): seed 0, 20 epochs, the trainer's lam = 0.99 and p0 = 100
(back-propagation: lr = 0.1, as in ``mapping_demo``); the training MSE changes
little after the first 5 epochs (joint_1 3.73 initially, 0.124 after 4, 0.112
after 20). They were not tuned on the held-out scenarios; the other seeds and
back-propagation are probes of ``docs/composite_report.md``. The whole
command takes about 6 s.

Agreement (in the file, ``agreement``): the classifier's decision against the
rule base's on the same samples (teacher forced: the inputs of the rule-base
run), per joint, overall (all joint-samples) and per scenario, beside the
agreement of "always control 2" (the majority class), the recall of each
control, balanced accuracy and Cohen's kappa (0: no better than chance given
the class frequencies). The rule base has memory (Rule 1, the windows of Rules
2, 3 and of the load rule) and the net does not: ``teacher_sources`` counts the
decisions each rule took.

The data-set hash is the SHA-256 of X (N x 11) then Y (N x 3), float64
little-endian, row-major, after the shapes as text.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import load_scenario

from nn_controllers.mrac import plant_settings
from rule_supervisor.base import Decision, Supervisor
from rule_supervisor.classifier import (CONTROL_1, CONTROL_2, DEFAULT_THRESHOLD, FORMAT, SIZES, VERSION, ClassifierSupervisor,
                         default_weights_file, feature_names, features)
from arm_interfaces.generated_file import out_problem, write_or_check
from arm_networks.mlp import InputScaler, Mlp
from rule_supervisor.registry import build_supervisor
from arm_networks.training import BackpropTrainer, RlsTrainer

PROG = "arm_train_classifier"
CONTROLLER = "mrac2"
JOINTS = ARM_JOINTS
# One scenario per row of Table 3.1 (the table's objective -> the control the rule base should pick).
TRAINING = (
    ("learning_preamble", "fast convergence rate (control 2): the 0.2 s learning signal alone, estimators "
                          "starting from their initial values"),
    ("coupling_inertia", "tracking of rapidly varying coupling inertia terms (control 1); its start at 0.2 s is "
                         "an acceleration discontinuity (Rule 2), so Table 3.1's row 'both fast convergence and "
                         "coupling (control 2)' has no training motion"),
    ("effective_inertia", "tracking of rapidly varying effective inertia terms (control 2)"),
    ("step", "robustness to discontinuities (control 1): the acceleration jump at 0.4 s (Rule 2); the rule "
             "base's test on the model parameters themselves is off in the bundled configuration"),
    ("power_failure", "robustness to power failures (control 1, Rule 3)"),
    ("unknown_load", "robustness when grasping unknown loads (control 1)"),
    ("parabolic", "default case (control 2): high-speed smooth motion (an end-effector parabola)"),
)
HELD_OUT = ("composite", "mismatched_start", "cartesian_goal")
DEFAULTS = {"seed": 0, "epochs": 20, "algorithm": "rls", "lam": 0.99, "p0": 100.0, "lr": 0.1,
            "actuator": "dc_motor"}
ACTUATORS = ("dc_motor", "torque")   # the text's plant first, then the alternative
ALGORITHMS = ("rls", "backprop")
DATA_HASH = "sha256 of the shapes 'N,11;N,3' then X then Y, float64 little-endian row-major"


# -- the data set -------------------------------------------------------------------
class _Teacher(Supervisor):
    """The rule base, recording every sample's classifier inputs and its decisions."""

    name = "rules"

    def __init__(self, rules: Supervisor):
        self.rules = rules
        self.x, self.y, self.sources = [], [], []

    def reset(self, obs, variants):
        self.rules.reset(obs, variants)

    def decide(self, obs, diagnostics) -> list[Decision]:
        decisions = self.rules.decide(obs, diagnostics)
        self.x.append(features(obs))
        self.y.append([d.variant for d in decisions])
        self.sources.append([d.source for d in decisions])
        return decisions


@dataclass
class Part:
    """The samples of one scenario."""

    scenario: str
    X: np.ndarray          # (n, 11)
    Y: np.ndarray          # (n, 3) the rule base's decisions, 1 or 2
    sources: list          # (n, 3) the rule that took each decision


def teacher_plant(actuator: str = DEFAULTS["actuator"]) -> PlantConfig:
    """The plant of the teacher's runs: the text's (DC motors) unless told otherwise."""
    return PlantConfig(actuator=actuator).validate()


def collect(scenario: str, controller: str = CONTROLLER, plant: PlantConfig | None = None,
            thresholds=None) -> Part:
    """Run ``scenario`` under ``controller`` (with the plant's MRAC settings) supervised by the rule base
    of ``thresholds`` (None: the bundled file); its samples."""
    from arm_runtime.engine import build_controllers, run_closed_loop

    plant = (plant or teacher_plant()).validate()
    teacher = _Teacher(build_supervisor("rules", JOINTS, plant.control_period, thresholds))
    log = run_closed_loop(load_scenario(scenario),
                          build_controllers(controller, JOINTS, plant.control_period, None,
                                            plant_settings(plant.actuator) or None),
                          plant, supervisor=teacher)
    if log.status != FINISHED:
        raise RuntimeError(f"{scenario} under {controller} + rules did not finish: {log.status} {log.message}")
    return Part(scenario, np.array(teacher.x), np.array(teacher.y, dtype=float), teacher.sources)


def stack(parts: list[Part]) -> tuple[np.ndarray, np.ndarray]:
    return np.vstack([p.X for p in parts]), np.vstack([p.Y for p in parts])


def data_hash(X: np.ndarray, Y: np.ndarray) -> str:
    h = hashlib.sha256(f"{X.shape[0]},{X.shape[1]};{Y.shape[0]},{Y.shape[1]}".encode())
    h.update(np.ascontiguousarray(X, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(Y, dtype="<f8").tobytes())
    return h.hexdigest()


# -- agreement ------------------------------------------------------------------------
def agreement_stats(pred, target) -> dict:
    """Agreement of decisions ``pred`` with ``target`` (arrays of 1/2), and what chance would give."""
    pred, target = np.asarray(pred).ravel(), np.asarray(target).ravel()
    n = int(target.size)
    agree = float(np.mean(pred == target)) if n else float("nan")
    out = {"samples": n, "agreement": agree,
           "always_control_2": float(np.mean(target == CONTROL_2)) if n else float("nan")}
    recalls = {}
    for c in (CONTROL_1, CONTROL_2):
        m = target == c
        out[f"teacher_control_{c}"] = int(m.sum())
        out[f"classifier_control_{c}"] = int((pred == c).sum())
        recalls[c] = float(np.mean(pred[m] == c)) if m.any() else None
        out[f"recall_control_{c}"] = recalls[c]
    present = [r for r in recalls.values() if r is not None]
    out["balanced_accuracy"] = float(np.mean(present)) if present else None
    # Cohen's kappa: agreement beyond what independent decisions with these frequencies would give.
    if n:
        pe = sum(float(np.mean(pred == c)) * float(np.mean(target == c)) for c in (CONTROL_1, CONTROL_2))
        out["kappa"] = (agree - pe) / (1.0 - pe) if pe < 1.0 else None
    else:
        out["kappa"] = None
    return out


def agreement(cls: ClassifierSupervisor, parts: list[Part]) -> dict:
    """Per joint, overall and per scenario agreement of ``cls`` with the rule base on ``parts``."""
    X, Y = stack(parts)
    pred = cls.classify(cls.scores(X))
    out = {"overall": agreement_stats(pred, Y),
           "per_joint": {j: agreement_stats(pred[:, i], Y[:, i]) for i, j in enumerate(cls.joint_names)},
           "per_scenario": {}}
    row = 0
    for p in parts:
        n = p.X.shape[0]
        out["per_scenario"][p.scenario] = {
            "overall": _short(agreement_stats(pred[row:row + n], p.Y)),
            "per_joint": {j: _short(agreement_stats(pred[row:row + n, i], p.Y[:, i]))
                          for i, j in enumerate(cls.joint_names)}}
        row += n
    return out


def _short(stats: dict) -> dict:
    return {k: stats[k] for k in ("samples", "agreement", "always_control_2", "recall_control_1", "kappa")}


# -- training -------------------------------------------------------------------------
def settings_of(config: dict) -> dict:
    """The settings of the chosen algorithm (what the file records)."""
    if config["algorithm"] == "rls":
        return {"lam": config["lam"], "p0": config["p0"], "trace_max": "trace of P(0) = p0 (n_l + 1)",
                "order": "shuffle"}
    return {"lr": config["lr"], "momentum": 0.0, "order": "shuffle"}


def train_nets(X, Y, config: dict, progress: bool = True) -> tuple[dict, dict]:
    """One net per joint trained on (X, Y[:, j]); returns ({joint: Mlp}, {joint: training record})."""
    algorithm, seed, epochs = config["algorithm"], int(config["seed"]), int(config["epochs"])
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    if epochs < 0:
        raise ValueError(f"epochs must be >= 0, got {epochs}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError("training data must be finite")
    scaler = InputScaler.fit(X, "range")
    nets, records = {}, {}
    with tqdm(total=len(JOINTS) * epochs, unit="epoch", file=sys.stderr, disable=not progress,
              desc=f"{PROG} ({algorithm})") as bar:
        for i, joint in enumerate(JOINTS):
            net = Mlp.create(SIZES, seed=seed, scaler=scaler)
            if algorithm == "rls":
                trainer = RlsTrainer(net, lam=config["lam"], p0=config["p0"], order="shuffle", seed=seed)
            else:
                trainer = BackpropTrainer(net, lr=config["lr"], order="shuffle", seed=seed)
            y = Y[:, i]
            curve = [net.mse(X, y)]
            bar.set_postfix_str(joint)
            for _ in range(epochs):
                trainer.epoch(X, y)
                curve.append(trainer.net.mse(X, y))
                bar.update()
            nets[joint] = trainer.net
            records[joint] = {"mse_curve": curve, "samples_presented": trainer.samples,
                              "rejected_samples": trainer.rejected}
            if algorithm == "rls":
                records[joint]["trace_scalings"] = trainer.trace_scalings
    return nets, records


def build_document(config: dict, progress: bool = True, parts=None, thresholds=None) -> dict:
    """Regenerate everything: data set, nets, agreement; the weights file as a dict.
    ``parts`` = (training parts, held-out parts) to reuse data already collected (on the plant of
    ``config["actuator"]``); ``thresholds``: the rule base's parameter file (None: the bundled one)."""
    if parts is None:
        scen = [s for s, _ in TRAINING] + list(HELD_OUT)
        plant = teacher_plant(config["actuator"])
        collected = [collect(s, plant=plant, thresholds=thresholds)
                     for s in tqdm(scen, unit="run", file=sys.stderr, disable=not progress, desc=f"{PROG} data")]
        parts = (collected[:len(TRAINING)], collected[len(TRAINING):])
    train_parts, held_parts = parts
    X, Y = stack(train_parts)
    nets, records = train_nets(X, Y, config, progress)
    cls = ClassifierSupervisor(nets, DEFAULT_THRESHOLD)
    Xh, Yh = stack(held_parts)
    train = {"algorithm": config["algorithm"], "seed": int(config["seed"]), "epochs": int(config["epochs"]),
             "settings": settings_of(config),
             "initial_weights": f"Mlp.create({list(SIZES)}, seed) for every joint",
             "input_scaler": "InputScaler.fit(training X, 'range'): every input onto [-1, 1], shared by the nets",
             "targets": "the rule base's decision for sample k+1: 1 (control 1) or 2 (control 2)",
             "per_joint": records}
    return {
        "format": FORMAT,
        "version": VERSION,
        "command": _command(config, thresholds),
        "joints": list(JOINTS),
        "sizes": list(SIZES),
        "inputs": feature_names(JOINTS),
        "input_reading": "desired position, velocity and acceleration at k+1 of joints 1-3 "
                         "(Observation.reference_next), power status of sample k (1 on, 0 failed), load status "
                         "of sample k (0 none, 1 grasped); see rule_supervisor/classifier.py",
        "threshold": DEFAULT_THRESHOLD,
        "output": "score < threshold: control 1; else control 2 (in force from sample k+1)",
        "data": {
            "teacher": "rule_supervisor.rules.RuleBase with the "
                       + ("bundled config/supervisor.yaml" if thresholds is None else f"thresholds of {thresholds}"),
            "controller": f"{CONTROLLER} (decentralized MRAC starting on control 2), bundled parameters"
                          + (", DC motor settings (nn_controllers.mrac.DC_MOTOR_SETTINGS)"
                             if config["actuator"] == "dc_motor" else ""),
            "plant": ("DC motors driven by armature voltages (the text's reading)" if config["actuator"] == "dc_motor"
                      else f"{config['actuator']} (an alternative reading)"),
            "training_scenarios": [{"scenario": s, "table_3_1": row} for s, row in TRAINING],
            "held_out_scenarios": list(HELD_OUT),
            "samples": {"training": int(X.shape[0]), "held_out": int(Xh.shape[0]),
                        "per_scenario": {p.scenario: int(p.X.shape[0]) for p in train_parts + held_parts}},
            "teacher_control_1": {p.scenario: [int(v) for v in (p.Y == CONTROL_1).sum(axis=0)]
                                  for p in train_parts + held_parts},
            "teacher_sources": {p.scenario: dict(sorted(Counter(s for row in p.sources for s in row).items()))
                                for p in train_parts + held_parts},
            "training_sha256": data_hash(X, Y),
            "held_out_sha256": data_hash(Xh, Yh),
            "hash": DATA_HASH,
        },
        "training": train,
        "agreement": {"training": agreement(cls, train_parts), "held_out": agreement(cls, held_parts)},
        "nets": {j: nets[j].to_dict() for j in JOINTS},
    }


def _command(config: dict, thresholds=None) -> str:
    parts = [PROG]
    for key in ("seed", "epochs", "algorithm", "actuator"):
        if config[key] != DEFAULTS[key]:
            parts.append(f"--{key} {config[key]}")
    for key in ("lam", "p0") if config["algorithm"] == "rls" else ("lr",):
        if config[key] != DEFAULTS[key]:
            parts.append(f"--{key} {config[key]!r}")
    if thresholds is not None:
        parts.append(f"--thresholds {thresholds}")
    return " ".join(parts)


def render(doc: dict) -> str:
    """The file's text: JSON, floats as ``repr`` (exact), no NaN."""
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def config_from(seed=None, epochs=None, algorithm=None, lam=None, p0=None, lr=None, actuator=None) -> dict:
    given = {"seed": seed, "epochs": epochs, "algorithm": algorithm, "lam": lam, "p0": p0, "lr": lr,
             "actuator": actuator}
    return {k: (DEFAULTS[k] if v is None else v) for k, v in given.items()}


# -- the command ----------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Regenerate the NN classifier's data set (rule base as "
                                "teacher) and weights, deterministically, into rule_supervisor/config/"
                                "classifier.json.")
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"], help="initial weights and sample order "
                   "(default %(default)s)")
    p.add_argument("--epochs", type=int, default=DEFAULTS["epochs"], help="passes over the data (default %(default)s)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default=DEFAULTS["algorithm"],
                   help="per-neuron RLS (3.34)-(3.36) or back-propagation (3.23) (default %(default)s)")
    p.add_argument("--lam", type=float, default=DEFAULTS["lam"], help="RLS forgetting factor (default %(default)s)")
    p.add_argument("--p0", type=float, default=DEFAULTS["p0"], help="RLS P(0) = p0 I (default %(default)s)")
    p.add_argument("--lr", type=float, default=DEFAULTS["lr"], help="back-propagation step mu (default %(default)s)")
    p.add_argument("--actuator", choices=ACTUATORS, default=DEFAULTS["actuator"],
                   help="plant of the teacher's runs: dc_motor (the text's, default) or torque (the alternative)")
    p.add_argument("--thresholds", type=Path, default=None, metavar="FILE",
                   help="the rule base's parameter file (default: the bundled rule_supervisor/config/supervisor.yaml)")
    p.add_argument("--out", type=Path, default=None, metavar="FILE",
                   help="weights file (default: the bundled rule_supervisor/config/classifier.json)")
    p.add_argument("--check", action="store_true",
                   help="regenerate in memory and exit 1 if it differs from FILE (nothing is written)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    return p


def summary(doc: dict) -> str:
    lines = []
    for which in ("training", "held_out"):
        a = doc["agreement"][which]
        cells = ", ".join(f"{j} {100 * a['per_joint'][j]['agreement']:.1f} %" for j in doc["joints"])
        lines.append(f"agreement with the rule base, {which.replace('_', '-')}: overall "
                     f"{100 * a['overall']['agreement']:.1f} % (always control 2: "
                     f"{100 * a['overall']['always_control_2']:.1f} %, kappa {a['overall']['kappa']:.2f}); {cells}")
    return "\n".join(lines)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.epochs < 0:
        print(f"{PROG}: error: --epochs must be >= 0", file=sys.stderr)
        return 2
    out = default_weights_file() if args.out is None else args.out
    problem = None if args.check else out_problem(out)
    if problem:
        print(f"{PROG}: error: {problem}", file=sys.stderr)
        return 2
    config = config_from(args.seed, args.epochs, args.algorithm, args.lam, args.p0, args.lr, args.actuator)
    start = time.perf_counter()
    try:
        text = render(build_document(config, progress=not args.quiet, thresholds=args.thresholds))
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    if not (args.check or args.quiet):
        print(summary(json.loads(text)))
    return write_or_check(PROG, out, text, _command(config, args.thresholds), elapsed, args.check, args.quiet)


if __name__ == "__main__":
    raise SystemExit(main())
