"""The claims of Sec. 3.3-3.4.1 (SEED_NOTES 1.4), fixed before the runs: each a predicate over measured metrics,
its OCR line and the ledger readings holding its thresholds.

*Best* in a motion: the lowest RMS end-effector error among the controllers run (a run that did not finish
counts as the worst); *beats*: a lower RMS end-effector error (by more than ``margin``). Claim (d) as the text
measures it, the convergence time within the learning signal (:func:`.runs.convergence_time`): in each motion
the times are strictly ordered control 1 > control 3 > control 2 ("not within" is the longest).
"""
from __future__ import annotations

import math

from arm_studies.common.claims import Claim
from stanford_arm_sim.plant import FINISHED

from .readings import LEDGER

CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED = "confirmed", "partly confirmed", "not confirmed", "not evaluated"
VERDICTS = (CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED)


def verdict(cases: list[dict]) -> str:
    """confirmed if every case holds, partly if some do, not confirmed if none; not evaluated without cases."""
    if not cases:
        return NOT_EVALUATED
    held = sum(c["holds"] for c in cases)
    return CONFIRMED if held == len(cases) else PARTLY if held else NOT_CONFIRMED


def _of_cases(measured, thresholds) -> str:
    return verdict(measured["cases"])


CLAIMS = (
    Claim("a", "All adaptive controls beat computed torque in every motion.",
          "Evidently both adaptive controllers yield better perfonnance compared to the computed torque controller.",
          _of_cases, ("margin",), VERDICTS),
    Claim("b", "Control 2 is best for high-speed smooth motions (parabolic, step, effective inertia).",
          "Model 2 yields faster convergence and hence excels in high speed tracking of trajectories with "
          "relatively smooth acceleration profiles.", _of_cases, (), VERDICTS),
    Claim("c", "Control 1 is best with rapidly varying coupling inertia, power failure and an unknown load.",
          "Model 1, on the other hand, is superior in compensating for coupling inertia disturbances with rapidly "
          "varying or discontinuous joint accelerations.", _of_cases, (), VERDICTS),
    Claim("d", "Learning time: control 1 > control 3 > control 2.",
          "the learning time of control 1 is longer than that for control 3, followed by control 2.",
          _of_cases, ("convergence_fraction", "convergence_start"), VERDICTS),
)
BY_ID = {c.id: c for c in CLAIMS}
SETTLING = Claim("d_settling", "Learning time measured as settling after events (1 mm band): control 1 > "
                 "control 3 > control 2.", BY_ID["d"].ocr, _of_cases, ("band",), VERDICTS)


def index(metrics) -> dict:
    """{(scenario, controller): metrics} from a list of metric dicts."""
    return {(m["scenario"], m["controller"]): m for m in metrics}


def score(m: dict, key: str = "rms_ee_error") -> float:
    """``m[key]``; +inf for a run that did not finish (it counts as the worst)."""
    return float(m[key]) if m.get("status", FINISHED) == FINISHED else math.inf


def scenarios_of(by: dict) -> list[str]:
    return list(dict.fromkeys(s for s, _ in by))


def _claim(key: str, cases: list[dict], ledger, note: str = "") -> dict:
    claim = BY_ID[key]
    return {"claim": key, "statement": claim.statement, "verdict": claim.judge({"cases": cases}, ledger),
            "holds": sum(c["holds"] for c in cases), "cases": len(cases), "details": cases, "note": note}


def claim_a(by: dict, ledger=LEDGER) -> dict:
    """(a): in every scenario, every adaptive control has a lower RMS end-effector error than computed torque."""
    cases, baseline, margin = [], ledger.value("baseline"), ledger.value("margin")
    for s in scenarios_of(by):
        if (s, baseline) not in by:
            continue
        base = score(by[(s, baseline)])
        for c in ledger.value("adaptive"):
            if (s, c) not in by:
                continue
            rms, mx = score(by[(s, c)]), score(by[(s, c)], "max_ee_error")
            cases.append({"scenario": s, "controller": c, "holds": rms < base - margin,
                          "rms_ee_error": rms, "baseline_rms_ee_error": base,
                          "max_ee_error": mx, "baseline_max_ee_error": score(by[(s, baseline)], "max_ee_error"),
                          "ratio": rms / base if base > 0 and math.isfinite(base) else None})
    return _claim("a", cases, ledger)


def best(by: dict, scenario: str, key: str = "rms_ee_error") -> tuple[str, float]:
    """The controller with the lowest ``key`` in ``scenario`` (ties: the first in run order)."""
    runs = [(c, score(m, key)) for (s, c), m in by.items() if s == scenario]
    return min(runs, key=lambda r: r[1])


def claim_best(key: str, by: dict, winner: str, scenarios, ledger=LEDGER) -> dict:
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
    return _claim(key, cases, ledger)


def claim_b(by: dict, ledger=LEDGER) -> dict:
    return claim_best("b", by, "mrac2", ledger.value("smooth"), ledger)


def claim_c(by: dict, ledger=LEDGER) -> dict:
    return claim_best("c", by, "mrac1", ledger.value("discontinuous"), ledger)


def _lt(m: dict, key: str = "learning_time") -> float:
    """Learning (convergence) time, +inf for "never" or a run that did not finish."""
    lt = m.get(key)
    return math.inf if lt is None or m.get("status", FINISHED) != FINISHED else float(lt)


def claim_d(by: dict, key: str = "convergence_time", ledger=LEDGER) -> dict:
    """(d): in each scenario, learning time of control 1 > control 3 > control 2 (strictly; "never" is
    longest). ``key``: ``convergence_time`` (the text's: convergence within the learning signal) or
    ``learning_time`` (settling after events: the last exit from the band)."""
    cases, order = [], ledger.value("learning_order")
    for s in scenarios_of(by):
        if not all((s, c) in by and key in by[(s, c)] for c in order):
            continue
        lts = [_lt(by[(s, c)], key) for c in order]
        holds = all(a > b for a, b in zip(lts, lts[1:]))
        tie = len(set(lts)) == 1
        cases.append({"scenario": s, "holds": holds, "tie": tie,
                      "learning_time": {c: (None if math.isinf(v) else v) for c, v in zip(order, lts)},
                      "band": by[(s, order[0])].get("learning_band"), "key": key})
    ties = sum(c["tie"] for c in cases)
    note = f"{ties} of {len(cases)} motions: all three learning times equal" if ties else ""
    return _claim("d", cases, ledger, note)


def evaluate_claims(metrics, ledger=LEDGER) -> list[dict]:
    """Every claim's verdict and evidence, computed from a list of metric dicts."""
    by = index(metrics)
    return [claim_a(by, ledger), claim_b(by, ledger), claim_c(by, ledger), claim_d(by, ledger=ledger)]


def settling_claim(metrics, ledger=LEDGER) -> dict:
    """(d) measured by the band metric instead: settling after events (an alternative, not the text's)."""
    return claim_d(index(metrics), "learning_time", ledger)
