"""The mapping study's runs, as data: one :class:`~arm_graph.sweep_study.StudyRun` per
(task, net, initialisation, algorithm, setting), every setting taken from the ledger.

Protocol: a training set of ``samples`` inputs uniform on ``[-1, 1]^2`` (one draw per task),
trained on-line, one sample at a time, ``epochs`` passes, the sample order reshuffled each
epoch (the same order for every run of one initialisation); ``Mlp.create(sizes, seed)`` gives
the initial weights, the same for RLS (3.34)-(3.36) and back-propagation (3.23).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable

import numpy as np

from arm_graph.sweep_study import StudyRun
from arm_networks.mlp import Mlp
from arm_networks.training import epochs_to_reach, train_backprop, train_rls

from .claims import ALGORITHMS, LABEL, holds, judge
from .readings import LEDGER


@dataclass(frozen=True)
class Task:
    name: str
    formula: str
    stands_for: str
    f: Callable[[np.ndarray], np.ndarray]


def _sine_product(X):
    return np.sin(np.pi * X[:, 0]) * np.cos(0.5 * np.pi * X[:, 1])


def _gaussian_bump(X):
    return np.exp(-3.0 * ((X[:, 0] - 0.2) ** 2 + (X[:, 1] + 0.1) ** 2))


_TASKS = {
    "sine_product": Task("sine_product", "y = sin(pi x1) cos(pi x2 / 2)", "(3.37), Fig. 3.15", _sine_product),
    "gaussian_bump": Task("gaussian_bump", "y = exp(-3 ((x1 - 0.2)^2 + (x2 + 0.1)^2))", "(3.38), Fig. 3.16",
                          _gaussian_bump),
}


def tasks(ledger=LEDGER) -> dict[str, Task]:
    return {name: _TASKS[name] for name in ledger.value("tasks")}


def grid(ledger=LEDGER) -> dict[str, list[dict]]:
    """Each algorithm's settings: RLS ``lam`` with ``P(0) = p0 I``, back-propagation ``lr``."""
    p0 = ledger.value("rls_p0")
    return {"rls": [{"lam": lam, "p0": p0} for lam in ledger.value("rls_lam")],
            "backprop": [{"lr": lr} for lr in ledger.value("backprop_lr")]}


# The ledger's words for what the code does: a reading whose value is not one of these is refused.
INPUTS = {"uniform on [-1, 1]^2": lambda rng, n: rng.uniform(-1.0, 1.0, size=(n, 2))}
TRACE_MAX = {"trace(P(0))": None}                   # None: train_rls bounds trace(P) by its initial value
SELECTION = {"lowest median final training MSE": lambda o: o["median_final_mse"]}
STATISTIC = {"median over the initialisations": np.median}


def task_data(task: Task, samples: int, seed: int, points: int, inputs: str = "uniform on [-1, 1]^2"):
    """Training inputs (drawn from ``seed`` and the task) and the test grid of ``points`` x ``points``."""
    rng = np.random.default_rng([seed, list(_TASKS).index(task.name)])
    X = INPUTS[inputs](rng, samples)
    g = np.linspace(-1.0, 1.0, points)
    G = np.array([(a, b) for a in g for b in g])
    return X, task.f(X)[:, None], G, task.f(G)[:, None]


def train_one(config: dict) -> dict:
    """One training run (the study function of the sweep runner): its MSE curve and test MSE."""
    c = config
    X, Y, G, YG = task_data(_TASKS[c["task"]], c["samples"], c["seed"], c["test_grid"], c["inputs"])
    net = Mlp.create(tuple(c["sizes"]), seed=c["weights_seed"])
    order_seed = c["seed"] * 1000 + 500 + c["init"]
    s = c["setting"]
    if c["algorithm"] == "rls":
        trained, curve = train_rls(net, X, Y, c["epochs"], lam=s["lam"], p0=s["p0"], order=c["order"],
                                   trace_max=TRACE_MAX[c["trace_max"]], seed=order_seed)
    else:
        trained, curve = train_backprop(net, X, Y, c["epochs"], lr=s["lr"], order=c["order"], seed=order_seed)
    return {"curve": [float(v) for v in curve], "test_mse": float(trained.mse(G, YG))}


def plan(ledger=LEDGER) -> list[StudyRun]:
    """Every run; the same initial weights for both algorithms of one initialisation if ``same_start``."""
    nets, g, points = ledger.value("nets"), grid(ledger), ledger.value("test_grid")
    samples, epochs, inits, seed = ledger.values("samples", "epochs", "inits", "seed")
    fixed = {"samples": samples, "epochs": epochs, "seed": seed, "test_grid": points, "inputs": ledger.value("inputs"),
             "order": ledger.value("order"), "trace_max": ledger.value("rls_trace_max")}
    same = ledger.value("same_start")
    return [StudyRun("arm_studies.mapping.runs:train_one",
                     {"task": t, "net": n, "sizes": list(nets[n]), "init": i, "algorithm": a, "setting": s,
                      "weights_seed": seed * 1000 + i + (0 if same else 100 * ALGORITHMS.index(a)), **fixed})
            for t in tasks(ledger) for n in nets for i in range(inits) for a in ALGORITHMS for s in g[a]]


def _rounded(curve: np.ndarray) -> list[float]:
    """A curve with 4 significant digits (the plot's resolution), to keep summary.json small."""
    return [float(f"{v:.4g}") for v in curve]


def _option(rows, thresholds: dict, early, stat) -> dict:
    curves = np.array([r["curve"] for r in rows])
    finals = curves[:, -1]
    reach = {k: [epochs_to_reach(c, v) for c in curves] for k, v in thresholds.items()}
    return {"median_final_mse": float(stat(finals)), "final_mse": finals.tolist(),
            "epochs_to_threshold": reach,
            "median_epochs_to_threshold": {k: float(stat([np.inf if e is None else e for e in v]))
                                           for k, v in reach.items()},
            "median_test_mse": float(stat([r["test_mse"] for r in rows])),
            "median_mse_after": {str(e): float(stat(curves[:, e])) for e in early if e < curves.shape[1]},
            "median_curve": _rounded(stat(curves, axis=0)),
            "min_curve": _rounded(curves.min(axis=0)), "max_curve": _rounded(curves.max(axis=0))}


def setting_label(a: str, setting: dict, g: dict) -> str:
    """``RLS lam 0.99``: the keys of ``setting`` that vary over the algorithm's grid."""
    return f"{LABEL[a]} " + ", ".join(f"{k} {v:g}" for k, v in setting.items() if len({x[k] for x in g[a]}) > 1)


def fixed_settings(options: dict, nets, ledger) -> dict:
    """The claims' checks with one fixed setting per algorithm for both nets, instead of the best of each grid:
    ``{"RLS lam 0.99 / backprop lr 0.1": {claim: [holds]}}`` over every pair of settings."""
    g = grid(ledger)
    out = {}
    for i, sr in enumerate(g["rls"]):
        for j, sb in enumerate(g["backprop"]):
            fixed = {}
            for n in nets:
                fixed[f"rls/{n}"] = options[(n, "rls")][i]
                fixed[f"backprop/{n}"] = options[(n, "backprop")][j]
            out[f"{setting_label('rls', sr, g)} / {setting_label('backprop', sb, g)}"] = holds(fixed, ledger)
    return out


def summarise(runs: list[StudyRun], results: list[dict], ledger=LEDGER) -> dict:
    """The summary (``summary.json``): per task, net and algorithm the best setting and the whole grid."""
    by_key = {}
    for run, res in zip(runs, results):
        c = run.config
        by_key.setdefault((c["task"], c["net"], c["algorithm"], json.dumps(c["setting"], sort_keys=True)),
                          []).append((c["init"], res))
    samples, epochs, inits, seed = ledger.values("samples", "epochs", "inits", "seed")
    fractions, nets, g = ledger.value("thresholds"), ledger.value("nets"), grid(ledger)
    early, points = ledger.value("early_epochs"), ledger.value("test_grid")
    stat, best_of = STATISTIC[ledger.value("statistic")], SELECTION[ledger.value("selection")]
    summary = {"command": "python -m arm_studies.mapping --out docs/mapping",
               "samples": samples, "epochs": epochs, "inits": inits, "seed": seed,
               "thresholds": {k: f"MSE <= {v:g} x variance of the target (training set)" for k, v in fractions.items()},
               "nets": {n: {"sizes": list(s), "weights": Mlp.create(s).n_params} for n, s in nets.items()},
               "grid": g, "tasks": {}}
    for t, task in tasks(ledger).items():
        _, Y, _, _ = task_data(task, samples, seed, points, ledger.value("inputs"))
        var = float(np.var(Y))
        thresholds = {k: f * var for k, f in fractions.items()}
        all_options = {}
        entry = {"formula": task.formula, "stands_for": task.stands_for, "target_variance": var,
                 "threshold_mse": thresholds, "runs": {}}
        for n in nets:
            for a in ALGORITHMS:
                options = all_options[(n, a)] = []
                for s in g[a]:
                    rows = [r for _, r in sorted(by_key[(t, n, a, json.dumps(s, sort_keys=True))],
                                                 key=lambda r: r[0])]
                    options.append({"setting": s, **_option(rows, thresholds, early, stat)})
                best = min(options, key=best_of)
                entry["runs"][f"{a}/{n}"] = {**best, "grid": [
                    {"setting": o["setting"], "median_final_mse": o["median_final_mse"],
                     "median_epochs_to_threshold": o["median_epochs_to_threshold"]} for o in options]}
        entry["claims"] = judge(entry["runs"], ledger)
        entry["sensitivity"] = fixed_settings(all_options, nets, ledger)
        summary["tasks"][t] = entry
    return summary
