"""The claims of Examples 4.1-4.5, fixed before the runs: each a predicate over the measured numbers
with its thresholds read from the ledger. A claim's verdict is *confirmed* if it holds in every case
(gain readings, MSE readings, references), *partly confirmed* in some, *not confirmed* in none;
*not evaluable as stated* where the text does not give what the claim needs (4.2: the input and the step
sizes; 4.5: a comparison of identifiers, not of two commands held at the limit)."""
from __future__ import annotations

import math

from arm_studies.common.claims import Claim

from .probes import at, v
from .readings import LEDGER

CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED = "confirmed", "partly confirmed", "not confirmed", "not evaluated"
NOT_EVALUABLE = "not evaluable as stated"     # the text does not give enough to test the claim
VERDICTS = (CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED, NOT_EVALUABLE)


def verdict(cases: list[dict]) -> str:
    """confirmed if every case holds, partly if some do, not confirmed if none; not evaluated without cases."""
    if not cases:
        return NOT_EVALUATED
    held = sum(bool(c["holds"]) for c in cases)
    return CONFIRMED if held == len(cases) else PARTLY if held else NOT_CONFIRMED


def lower(a: float, b: float) -> bool:
    """a better (lower) than b; a non-finite value is the worst."""
    a, b = v(a), v(b)
    a = a if math.isfinite(a) else math.inf
    b = b if math.isfinite(b) else math.inf
    return a < b


def _41a(runs, th):
    return [{"gain": r["gain"], "definition": d, "mse_pass2": at(r["dynamic"][d], 2),
             "holds": bool(at(r["dynamic"][d], 2) < th["mse_target_41"])}
            for r in runs for d in th["mse_definitions"]]


def _41b(runs, th):
    cases = []
    lo, hi = th["static_mse_41"] / th["about"], th["static_mse_41"] * th["about"]
    for r in runs:
        for d in th["mse_definitions"]:
            c = r["static"][d]
            ok = len(c) - 1 >= th["passes_41"]["static"] and lo <= v(c[-1]) <= hi
            cases.append({"gain": r["gain"], "definition": d, "passes": len(c) - 1, "mse_last": v(c[-1]),
                          "holds": bool(ok)})
    return cases


def _41c(runs, th):
    cases = []
    for r in runs:
        for d in th["mse_definitions"]:
            a, b = at(r["dynamic"][d], 2), v(r["static"][d][-1])
            cases.append({"gain": r["gain"], "definition": d, "dynamic_pass2": a, "static_last": b,
                          "holds": bool(a < b)})
    return cases


def _42(r, th):
    a, b = v(r["dynamic"]["frozen"][-1]), v(r["static"]["frozen"][-1])
    return [{"dynamic": a, "static": b, "holds": bool(lower(a, b))}]


def _43(runs, th):
    return [{"gain": r["gain"], "reference": r["reference"], "dynamic": r["dynamic"]["rms"],
             "static": r["static"]["rms"], "holds": lower(r["dynamic"]["rms"], r["static"]["rms"])} for r in runs]


def _44a(r, th):
    key = f"{th['settle_threshold']:g}"
    d, s = r["dynamic"]["settled"][key], r["static"]["settled"][key]
    holds = (d if d is not None else math.inf) < (s if s is not None else math.inf)
    return [{"dynamic": d, "static": s, "holds": bool(holds)}]


def _44b(r, th):
    key, f = f"{th['settle_threshold']:g}", th["settle_factor"]
    cases = []
    for kind in ("dynamic", "static"):
        p, want = r[kind]["settled"][key], th["claimed_settle"][kind]
        ok = p is not None and want / f <= p <= want * f
        cases.append({"net": kind, "settled": p, "claimed": want, "holds": bool(ok)})
    return cases


def _45(runs, th):
    return [{"omega": r["omega"], "dynamic": r["dynamic"]["rms"], "static": r["static"]["rms"],
             "clipped": [r[k]["u_clips"] / th["samples_42"] for k in ("dynamic", "static")],
             "holds": lower(r["dynamic"]["rms"], r["static"]["rms"])} for r in runs]


def _verdict_42(m, th):
    return verdict(_42(m, th)) if th["evaluable_42"] else NOT_EVALUABLE


def _verdict_45(m, th):
    cases = _45(m, th)
    if any(share > th["saturated_share_45"] for c in cases for share in c["clipped"]):
        return NOT_EVALUABLE
    return verdict(cases)


CASES: dict = {}


def _claim(id, statement, ocr, cases, thresholds=(), rule=None):
    CASES[id] = cases
    return Claim(id, statement, ocr, rule or (lambda m, th: verdict(cases(m, th))), tuple(thresholds), VERDICTS)


_MSE = ("mse_definitions",)
CLAIMS = (
    _claim("4.1a", "Example 4.1: the dynamic network's MSE is below 1e-4 by the 2nd pass.",
           "The mean squared error reduces to very small values (less than 10-4 ) in the second cycle itself",
           _41a, ("mse_target_41",) + _MSE),
    _claim("4.1b", "Example 4.1: the static MLP (backprop, mu = 0.17) is still at about 3e-3 after 200 passes.",
           "After presenting the same input pattern 200 times, the mean squared error was only reduced to "
           "3 X lO-a with J1. = 0.17.", _41b, ("static_mse_41", "about", "passes_41") + _MSE),
    _claim("4.1c", "Example 4.1: the dynamic network after 2 passes is better than the static one after 200.",
           "The learning curve is also shown sketched in Fig. 4.3 to compare this performance with that resulting "
           "from the dynamic network.", _41c, _MSE),
    _claim("4.2", "Example 4.2: the dynamic identifier (2 + 2 nodes) identifies the continuous plant better than "
           "the static one (4 + 3 nodes).", "The dynamic network with N Nq, having 2 hidden nodes and N N\", having "
           "2 hidden nodes yields a better performance.", _42, ("evaluable_42",), _verdict_42),
    _claim("4.3", "Example 4.3: the dynamic controller tracks the model's trajectories better than the static one.",
           "These plots clearly show the superiority of the dynamic network and the learning rule used here.", _43),
    _claim("4.4a", "Example 4.4: the dynamic network's weights settle in fewer passes than the static one's.",
           "The weights were stabilized after 55 cycles ... in the static network case, and after 14 cycles ... in "
           "the dynamic network case.", _44a, ("settle_threshold",)),
    _claim("4.4b", "Example 4.4: they settle after about 14 (dynamic, mu = 0.1) and 55 (static, mu = 0.01) passes.",
           "The weights were stabilized after 55 cycles ... and after 14 cycles", _44b,
           ("settle_threshold", "settle_factor", "claimed_settle")),
    _claim("4.5", "Example 4.5: the dynamic controller tracks exp(-0.01 t) sin(w t) better than the static one.",
           "The performance of the neural controllers are shown in Fig. 4.13 and Fig. 4.14 for the dynamic neural "
           "net controller and in Fig. 4.15 and 4.16 for the static one", _45, ("saturated_share_45", "samples_42"),
           _verdict_45),
)
BY_ID = {c.id: c for c in CLAIMS}
MEASURED = {"4.1a": "example_41", "4.1b": "example_41", "4.1c": "example_41", "4.2": "example_42",
            "4.3": "example_43", "4.4a": "example_44", "4.4b": "example_44", "4.5": "example_45"}


def evaluate(cid: str, measured, ledger=LEDGER) -> dict:
    """One claim on its measured numbers: the verdict, the cases that hold, and the cases."""
    claim = BY_ID[cid]
    cases = CASES[cid](measured, claim.threshold_values(ledger))
    word = claim.judge(measured, ledger)
    return {"claim": cid, "statement": claim.statement, "verdict": word,
            "holds": sum(bool(c["holds"]) for c in cases), "cases": len(cases), "details": cases}


def evaluate_claims(result: dict, ledger=LEDGER) -> list[dict]:
    """Every verdict from the metrics alone (the test recomputes them from metrics.json)."""
    return [evaluate(c.id, result[MEASURED[c.id]], ledger) for c in CLAIMS]
