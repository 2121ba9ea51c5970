"""The probes of the Chapter 4 study: runs that explain verdicts and never change one (Example 4.1's
dynamic net with one thing changed, the static net from other seeds, both nets with psi at the true gain,
the best linear model, step-size probes of Examples 4.2 and 4.4), each a study run."""
from __future__ import annotations

import math

import numpy as np

from arm_graph.sweep_study import StudyRun

from .readings import LEDGER, MSE_DEFINITIONS
from .runs import example_41, example_42, example_44, ledger_of, record_41

HERE = "arm_studies.chapter4.probes"


def v(x) -> float:
    """A metric as a float; None (a non-finite value in metrics.json) is infinite."""
    return math.inf if x is None else float(x)


def at(curve, p):
    return v(curve[p]) if p < len(curve) else math.inf


def lowest(curve) -> float:
    return min(v(x) for x in curve)


def probe_41(config: dict) -> dict:
    """Example 4.1's dynamic net with the probe's one change (``kw``: psi_true, dyn_kw, dyn_mu)."""
    ledger = ledger_of(config)
    g, kw = config["gain"], config["kw"]
    r = example_41(g, {"dynamic": config["passes"]["dynamic"]}, ledger, dyn_kw=kw.get("dyn_kw"),
                   psi_fixed=g if kw.get("psi_true") else ledger.value("psi_fixed_41"),
                   dyn_mu=kw.get("dyn_mu", ledger.value("dyn_mu_41")), static=False)
    return {"probe": config["label"], "gain": g,
            "mse_pass2": {d: at(r["dynamic"][d], 2) for d in MSE_DEFINITIONS},
            "mse_min": {d: lowest(r["dynamic"][d]) for d in MSE_DEFINITIONS},
            "mse_last": {d: r["dynamic"][d][-1] for d in MSE_DEFINITIONS},
            "solver": r["dynamic_solver"]}


def probe_41_seed(config: dict) -> dict:
    r = example_41(config["gain"], config["passes"], ledger_of(config), static_seed=config["seed"], dynamic=False)
    return {"gain": config["gain"], "seed": config["seed"],
            "static_last": {d: v(r["static"][d][-1]) for d in MSE_DEFINITIONS}}


def probe_41_psi_true(config: dict) -> dict:
    g = config["gain"]
    r = example_41(g, config["passes"], ledger_of(config), psi_fixed=g)
    return {"gain": g, "dynamic_pass2": {d: at(r["dynamic"][d], 2) for d in MSE_DEFINITIONS},
            "static_last": {d: v(r["static"][d][-1]) for d in MSE_DEFINITIONS},
            "static_pass2": {d: at(r["static"][d], 2) for d in MSE_DEFINITIONS}}


def linear_fits(ledger=LEDGER) -> list[dict]:
    """The best a model of this form can do: least squares of phi on [y(k), y(k-1), 1] (linear + constant)."""
    out = []
    for g in ledger.value("gains_41"):
        u, y = record_41(g, ledger)
        for psi in (ledger.value("psi_fixed_41"), g):
            A = np.column_stack([y[1:-1], y[:-2], np.ones(len(y) - 2)])
            b = y[2:] - psi * u[1:-1]
            res = b - A @ np.linalg.lstsq(A, b, rcond=None)[0]
            out.append({"gain": g, "psi": psi, "linear_fit_mse": float(np.mean(res ** 2)),
                        "target_variance": float(np.var(b))})
    return out


def probe_42(config: dict) -> dict:
    r = example_42(config["passes"], dyn_mu=config["mu"], which=("dynamic",), ledger=ledger_of(config))["dynamic"]
    return {"probe": config["label"], "frozen_last": r["frozen"][-1], "frozen_min": lowest(r["frozen"]),
            "apriori_last": r["a-priori"][-1], "solver": r["solver"]}


def probe_44(config: dict) -> dict:
    kind = config["which"][0]
    r = example_44(config)[kind]
    return {"settled": r["settled"], "mse_last": r["mse"][-1]}


def plan(npasses: dict, ledger=LEDGER) -> dict:
    """The probes' runs by name, in the order metrics.json lists them."""
    p41, gains = npasses["example_41"], ledger.value("gains_41")
    runs = {}
    for label, mu in ledger.value("probes_42"):
        runs[f"42 {label}"] = StudyRun(f"{HERE}:probe_42", {"label": label, "mu": mu, "passes": npasses["example_42"]})
    for label, kw in ledger.value("probes_41"):
        for g in gains:
            runs[f"41 {label} gain {g:g}"] = StudyRun(f"{HERE}:probe_41", {"label": label, "kw": kw, "gain": g,
                                                                            "passes": p41})
    for g in gains:
        for seed in ledger.value("probe_seeds_41"):
            runs[f"41 seed {seed} gain {g:g}"] = StudyRun(f"{HERE}:probe_41_seed", {"gain": g, "seed": seed,
                                                                                     "passes": p41})
    for g in gains:
        runs[f"41 psi true gain {g:g}"] = StudyRun(f"{HERE}:probe_41_psi_true", {"gain": g, "passes": p41})
    for label, kw in ledger.value("probes_44"):
        runs[f"44 {label}"] = StudyRun(f"{HERE}:probe_44", {**kw, "passes": npasses["example_44"]})
    return runs


def assemble(results: dict, main: dict, ledger=LEDGER) -> dict:
    """The probes' section of metrics.json from the results by name (:func:`plan`) and the main runs'."""
    gains = ledger.value("gains_41")
    out = {"example_41": [results[f"41 {label} gain {g:g}"] for label, _ in ledger.value("probes_41") for g in gains],
           "example_41_static": linear_fits(ledger),
           "example_42": [results[f"42 {label}"] for label, _ in ledger.value("probes_42")],
           "example_44": {label: results[f"44 {label}"] for label, _ in ledger.value("probes_44")},
           "example_43_offline": [x for g in gains for x in main[f"41_43 gain {g:g}"]["offline_43"]],
           "example_45_offline": main["42_45"]["offline_45"]}
    out["example_41_seeds"] = [results[f"41 seed {s} gain {g:g}"] for g in gains for s in ledger.value("probe_seeds_41")]
    out["example_41_psi_true"] = [results[f"41 psi true gain {g:g}"] for g in gains]
    return out
