"""The claims of Sec. 3.3-3.4.1 (SEED_NOTES 1.4), fixed before the runs: each a predicate over measured metrics,
its OCR line and the ledger readings holding its thresholds.

*Beats*: a lower RMS end-effector error (by more than ``margin`` for claim (a); a run that did not finish counts as
the worst). Claims (b) and (c) are the text's comparison, control 2 against control 1 (``compared``); the best of
every controller run is shown beside it (*best* in a motion: the lowest RMS end-effector error). Claim (d) as the text
measures it, the convergence time within the learning signal (:func:`.runs.convergence_time`), on the motion the
text states it for (the effective-inertia motion): the times are strictly ordered control 1 > control 3 >
control 2 ("not within" is the longest); the other motions are extra rows, each distinct learning window once.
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
    Claim("b", "Control 2 beats control 1 in high-speed smooth motions (parabolic, step, effective inertia).",
          "Model 2 yields faster convergence and hence excels in high speed tracking of trajectories with "
          "relatively smooth acceleration profiles.", _of_cases, (), VERDICTS),
    Claim("c", "Control 1 beats control 2 with rapidly varying coupling inertia, power failure and an unknown "
          "load.",
          "Model 1, on the other hand, is superior in compensating for coupling inertia disturbances with rapidly "
          "varying or discontinuous joint accelerations.", _of_cases, (), VERDICTS),
    Claim("d", "Learning time on the effective-inertia motion: control 1 > control 3 > control 2.",
          "the learning time of control 1 is longer than that for control 3, followed by control 2.",
          _of_cases, ("convergence_fraction", "convergence_start"), VERDICTS),
)
BY_ID = {c.id: c for c in CLAIMS}
# The statements given a motion here (:mod:`.statements`): judged under the text's reading only.
STATEMENTS = {c.id: c for c in (
    Claim("e", "The rule base beats control 1 alone and control 2 alone in every motion, and switching at random "
          "(the median of the null model's runs) too.", "the resulting tracking performance is better than in the "
          "cases when either control 1 or control 2 is implemented throughout.", _of_cases, ("margin",), VERDICTS),
    Claim("f", "With coupling and convergence both of importance (the coupling motion begun cold from a mismatched "
          "start), control 2, the model with fewer parameters, beats control 1.",
          "vergence rate are of importance, the model with less number of parameters performs better.",
          _of_cases, (), VERDICTS),
    Claim("g", "After an acceleration discontinuity (the effective-inertia motion's at 0.85 s) control 1 beats "
          "control 2.", "The problem will manifest itself during periods of dominant coupling with discontinuous "
          "or rapidly varying joint accelerations.", _of_cases, ("event_transient",), VERDICTS),
)}
SETTLING = Claim("d_settling", "Learning time on the effective-inertia motion measured as settling after "
                 "events (1 mm band): control 1 > control 3 > control 2.", BY_ID["d"].ocr, _of_cases, ("band",), VERDICTS)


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


def claim_pair(key: str, by: dict, winner: str, rival: str, scenarios, ledger=LEDGER) -> dict:
    """``winner`` has a lower RMS end-effector error than ``rival`` in each of ``scenarios`` (the text's
    comparison); the best of all controllers run is kept beside it."""
    cases = []
    for s in scenarios:
        if (s, winner) not in by or (s, rival) not in by:
            continue
        name, value = best(by, s)
        by_max = best(by, s, "max_ee_error")[0]
        w, r = score(by[(s, winner)]), score(by[(s, rival)])
        cases.append({"scenario": s, "holds": w < r, "winner": winner, "rival": rival, "rival_rms_ee_error": r,
                      "winner_rms_ee_error": w, "best": name, "best_rms_ee_error": value, "best_by_max": by_max,
                      "rms_ee_error": {c: score(m) for (s2, c), m in by.items() if s2 == s},
                      "max_ee_error": {c: score(m, "max_ee_error") for (s2, c), m in by.items() if s2 == s}})
    return _claim(key, cases, ledger)


def claim_b(by: dict, ledger=LEDGER) -> dict:
    two, one = ledger.value("compared")
    return claim_pair("b", by, two, one, ledger.value("smooth"), ledger)


def claim_c(by: dict, ledger=LEDGER) -> dict:
    two, one = ledger.value("compared")
    return claim_pair("c", by, one, two, ledger.value("discontinuous"), ledger)


def _lt(m: dict, key: str = "learning_time") -> float:
    """Learning (convergence) time, +inf for "never" or a run that did not finish."""
    lt = m.get(key)
    return math.inf if lt is None or m.get("status", FINISHED) != FINISHED else float(lt)


def window_group(by: dict, s: str, key: str, order) -> tuple:
    """What makes two motions one learning window: for the convergence time, the bit-identical a-priori
    prediction errors of every control over the learning signal (``window_key``: motions that share a start
    pose share it); for the band metric, the motion itself."""
    keys = [by[(s, c)].get("window_key") for c in order]
    return tuple(keys) if key == "convergence_time" and None not in keys else (s,)


def claim_d(by: dict, key: str = "convergence_time", ledger=LEDGER) -> dict:
    """(d): learning time of control 1 > control 3 > control 2 (strictly; "never" is longest), on the motions
    the text states it for (``learning_motions``); the other motions are extra rows (``extra``), not counted.
    Motions with one learning window count once (the row of the first, ``motions`` naming them all).
    ``key``: ``convergence_time`` (the text's: convergence within the learning signal) or ``learning_time``
    (settling after events: the last exit from the band)."""
    order, stated, rows = ledger.value("learning_order"), ledger.value("learning_motions"), {}
    for s in scenarios_of(by):
        if not all((s, c) in by and key in by[(s, c)] for c in order):
            continue
        group = window_group(by, s, key, order)
        if group in rows:
            rows[group]["motions"].append(s)
            continue
        lts = [_lt(by[(s, c)], key) for c in order]
        rows[group] = {"scenario": s, "motions": [s], "holds": all(a > b for a, b in zip(lts, lts[1:])),
                       "tie": len(set(lts)) == 1,
                       "learning_time": {c: (None if math.isinf(v) else v) for c, v in zip(order, lts)},
                       "band": by[(s, order[0])].get("learning_band"), "key": key}
    for r in rows.values():
        r["stated"], r["label"] = any(m in stated for m in r["motions"]), " = ".join(r["motions"])
    cases = [r for r in rows.values() if r["stated"]]
    extra = [r for r in rows.values() if not r["stated"]]
    ties = sum(r["tie"] for r in rows.values())
    unit = "learning windows" if key == "convergence_time" else "motions"
    note = f"{ties} of {len(rows)} {unit}: all three learning times equal" if ties else ""
    return dict(_claim("d", cases, ledger, note), extra=extra,
                extra_holds=sum(r["holds"] for r in extra), windows=len(rows))


def evaluate_claims(metrics, ledger=LEDGER) -> list[dict]:
    """Every claim's verdict and evidence, computed from a list of metric dicts."""
    by = index(metrics)
    return [claim_a(by, ledger), claim_b(by, ledger), claim_c(by, ledger), claim_d(by, ledger=ledger)]


def settling_claim(metrics, ledger=LEDGER) -> dict:
    """(d) measured by the band metric instead: settling after events (an alternative, not the text's)."""
    return claim_d(index(metrics), "learning_time", ledger)
