"""The readings grid of the Chapter 4 study (issue 23), as study runs: the examples under every declared
reading of ``r_k`` and of Example 4.1's input, the start state of the dynamical nets' relaxation, and the
nets trained until their training error stops falling (the upper bounds of the learned rows)."""
from __future__ import annotations

import numpy as np

from arm_graph.sweep_study import StudyRun
from arm_networks.identification import FixedLearner, IdentificationModel, Regressor, identify, parameters

from . import inputs as I
from .nets import dynamic_learner, static_learner
from .readings import LEDGER
from .runs import ledger_of, learners_44, record_41, relative_changes
from .sensitivity import run_41, run_44, settled_table

HERE = "arm_studies.chapter4.grid"
INPUT_READINGS = ("r_k", "input_form_41")


def alternatives(ledger=LEDGER) -> list[tuple[str, dict]]:
    """``(label, readings)`` of every combination of the input readings, the text's first (readings {})."""
    out = []
    for label, alt in ledger.product(INPUT_READINGS):
        changed = {n: alt.value(n) for n in INPUT_READINGS if alt.value(n) != ledger.value(n)}
        out.append((label, changed))
    return out


def start_41(config: dict) -> dict:
    """Example 4.1's dynamic net at pass 2 under a reading, a start state and a gain, with its baselines."""
    ledger = ledger_of(config)
    return run_41(config["gain"], config["reading"], config["form"], passes=config["passes"], u0=config["u0"],
                  ledger=ledger)


def start_44(config: dict) -> dict:
    """Example 4.4's dynamic nets from the start state ``u0`` (settled pass per threshold and cap)."""
    ledger = ledger_of(config)
    npasses = config["passes"]
    caps = tuple(c for c in ledger.value("settle_caps") if c <= npasses) or (npasses,)
    r = run_44("dynamic", ledger.value("r_k"), npasses, config["u0"], ledger.value("settle_thresholds"), caps, ledger)
    return {"u0": config["u0"], "settled": {str(c): {f"{t:g}": s for t, s in row.items()} for c, row in
                                             r["settled"].items()}, "mse_last": r["mse"][-1], "solver": r["solver"]}


def _stopped(curve: list[float], window: int, tol: float) -> bool:
    """The training error has stopped falling: its lowest value has not fallen by a relative ``tol`` over the
    last ``window`` passes."""
    if len(curve) <= window:
        return False
    before, recent = min(curve[:-window]), min(curve[-window:])
    return not recent < before * (1.0 - tol)


def converge(config: dict) -> dict:
    """A learned row's upper bound: its net trained pass by pass until its training (a-priori) error stops
    falling (the ledger's ``converged``: window and tolerance; ``cap`` passes at most), Example 4.1 (one gain)
    or 4.4."""
    ledger = ledger_of(config)
    rule = ledger.value("converged")
    kind = config["kind"]
    if config["example"] == "4.1":
        u, y = record_41(config["gain"], ledger)
        delays, n, seed = ledger.value("delays_41"), ledger.value("nodes_41"), ledger.value("static_seeds")[0]
        phi = (dynamic_learner(2, n, ledger.value("dyn_mu_41"), ledger) if kind == "dynamic"
               else static_learner(2, n, ledger.value("static_mu_41"), seed, ledger))
        model = IdentificationModel(Regressor(tuple(delays["phi"])), Regressor(tuple(delays["psi"])), phi,
                                    FixedLearner(ledger.value("psi_fixed_41")))
        learners = (phi,)
    else:
        u = I.input_44(ledger.value("r_k"), ledger.value("samples"))
        y = I.record_chen(u)
        phi, psi = learners_44(kind, ledger)
        m = ledger.value("delays_44")
        model = IdentificationModel(Regressor((m,)), Regressor((m,)), phi, psi)
        learners = (phi, psi)
    apriori, thetas = [], [_theta(learners)]
    cap = config["cap"]
    while len(apriori) < cap and not _stopped(apriori, rule["window"], rule["tol"]):
        apriori.append(float(identify(model, y, u, passes=1, eval_each_pass=False)[1]))
        thetas.append(_theta(learners))
    frozen = float(identify(model, y, u, passes=0)[0])
    best = min(range(len(apriori)), key=apriori.__getitem__)
    return {"example": config["example"], "kind": kind, "gain": config.get("gain"), "passes": len(apriori),
            "stopped": len(apriori) < cap, "apriori_last": apriori[-1], "apriori_lowest": apriori[best],
            "lowest_at": best + 1, "frozen_last": frozen, "change_last": relative_changes(thetas[-2:])[0]}


def _theta(learners):
    return np.concatenate([parameters(x) for x in learners])


def plan(npasses: dict, scale: float = 1.0, ledger=LEDGER) -> dict:
    """The grid's runs by name: the examples under the alternative input readings (the text's reading is
    the study's main runs), the start states, the trained-to-convergence bounds."""
    runs = {}
    for label, changed in alternatives(ledger)[1:]:
        for g in ledger.value("gains_41"):
            runs[f"41_43 {label} gain {g:g}"] = StudyRun("arm_studies.chapter4.runs:examples_41_43", {
                "gain": g, "passes": npasses["example_41"], "probes": False, "readings": changed})
        if set(changed) == {"r_k"}:        # Example 4.4's input has no second form
            runs[f"44 {label}"] = StudyRun("arm_studies.chapter4.runs:example_44", {
                "passes": npasses["example_44"], "readings": changed})
    for reading in I.R_READINGS:
        for form in I.INPUT_FORMS_41:
            for g in ledger.value("gains_41"):
                for u0 in ledger.value("start_states"):
                    runs[f"start 41 {reading} {form} {g:g} {u0:g}"] = StudyRun(f"{HERE}:start_41", {
                        "gain": g, "reading": reading, "form": form, "u0": u0, "passes": 2})
    for u0 in ledger.value("start_states")[1:]:
        runs[f"start 44 {u0:g}"] = StudyRun(f"{HERE}:start_44", {"u0": u0, "passes": npasses["example_44"]})
    rule = ledger.value("converged")
    cap = max(rule["window"] + 2, int(round(rule["cap"] * scale)))
    for kind in ("dynamic", "static"):
        for g in ledger.value("gains_41"):
            runs[f"converge 4.1 {kind} {g:g}"] = StudyRun(f"{HERE}:converge", {"example": "4.1", "kind": kind,
                                                                                "gain": g, "cap": cap})
        runs[f"converge 4.4 {kind}"] = StudyRun(f"{HERE}:converge", {"example": "4.4", "kind": kind, "cap": cap})
    return runs


def _measured(done: dict, result: dict, label: str, changed: dict, gains) -> dict:
    if not changed:
        return {k: result[k] for k in ("example_41", "example_43", "example_44")}
    runs = [done[f"41_43 {label} gain {g:g}"] for g in gains]
    return {"example_41": [r["example_41"] for r in runs], "example_43": [x for r in runs for x in r["example_43"]],
            "example_44": done.get(f"44 {label}")}


def assemble(done: dict, result: dict, ledger=LEDGER) -> dict:
    """The readings section of metrics.json: the claims under every input reading (and, for 4.1a, every
    start state), the runs behind them, the evidence per reading, the settled pass over thresholds and caps,
    the trained-to-convergence bounds."""
    from .claims import evaluate

    gains, text_form = ledger.value("gains_41"), ledger.value("input_form_41")
    rows = []
    for label, changed in alternatives(ledger):
        m = _measured(done, result, label, changed, gains)
        row = {"label": label, "readings": changed,
               "verdicts": {c: evaluate(c, m[key], ledger)["verdict"] for c, key in
                            (("4.1b", "example_41"), ("4.1c", "example_41"), ("4.3", "example_43"))},
               "pass2": {f"{r['gain']:g}": {d: r["dynamic"][d][2] for d in ("frozen", "a-priori")}
                         for r in m["example_41"]},
               "static_last": {f"{r['gain']:g}": r["static"]["frozen"][-1] for r in m["example_41"]},
               "rms_43": [x["dynamic"]["rms"] for x in m["example_43"]] + [x["static"]["rms"] for x in m["example_43"]]}
        if m["example_44"] is not None:
            row["verdicts"].update({c: evaluate(c, m["example_44"], ledger)["verdict"] for c in ("4.4a", "4.4b")})
            row["settled_44"] = {k: m["example_44"][k]["settled"][f"{ledger.value('settle_threshold'):g}"]
                                 for k in ("dynamic", "static")}
        rows.append(row)
    starts = [done[k] for k in done if k.startswith("start 41 ")]
    verdicts_41a = {}
    for r in starts:
        verdicts_41a.setdefault(f"r_k = {r['reading']}, input_form_41 = {r['form']}, u(0) = {r['u0']:g}", []).append(
            {"gain": r["gain"], "dynamic": {"frozen": r["frozen"], "a-priori": r["a-priori"]}})
    verdicts_41a = {k: evaluate("4.1a", m, ledger)["verdict"] for k, m in verdicts_41a.items()}
    thresholds = ledger.value("settle_thresholds")
    settled = {}
    for kind in ("dynamic", "static"):
        ch = result["example_44"][kind]["changes"]
        caps = [c for c in ledger.value("settle_caps") if c <= len(ch)] or [len(ch)]
        settled[kind] = {f"{c}": {f"{t:g}": s for t, s in row.items()}
                         for c, row in settled_table(ch, thresholds, caps).items()}
    evidence = [I.input_evidence("4.1", r, f, ledger.value("samples")) for r in I.R_READINGS for f in I.INPUT_FORMS_41]
    evidence += [I.input_evidence("4.4", r, K=ledger.value("samples")) for r in I.R_READINGS]
    return {"rows": rows, "starts_41": starts, "verdicts_41a": verdicts_41a, "settled_table": settled, "starts_44": [done[k] for k in done if k.startswith("start 44 ")],
            "converged": {k[9:]: v for k, v in done.items() if k.startswith("converge ")},
            "evidence": evidence, "text_form": text_form}
