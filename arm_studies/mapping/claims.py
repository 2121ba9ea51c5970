"""The claims of Sec. 3.5.3, fixed before the runs: predicates over the medians of one task's runs.

Each claim is a list of checks (one per net, threshold or epoch); a check is undecided
(``None``) where neither algorithm reaches a threshold. A claim "holds" if all its decided
checks do, "holds in part" if some do.
"""
from __future__ import annotations

import math

import numpy as np

from arm_studies.common.claims import Claim

VERDICTS = ("holds", "holds in part", "does not hold", "undecided")
LABEL = {"rls": "RLS", "backprop": "backprop"}
ALGORITHMS = ("rls", "backprop")
NETS = ("3-layer", "4-layer")
LINE = ("the RLS algorithm yields a faster learning rate and a smaller steady-state error value than those "
        "resulting from the standard gradient descent algorithm")


def verdict(holds: list) -> str:
    decided = [h for h in holds if h is not None]
    if not decided:
        return "undecided"
    return "holds" if all(decided) else ("does not hold" if not any(decided) else "holds in part")


def fmt_epochs(v: float) -> str:
    return "never" if not math.isfinite(v) else f"{v:g}"


def _r(runs, a, n):
    return runs[f"{a}/{n}"]


def rls_faster(runs: dict, th: dict) -> list[dict]:
    out = []
    for n in NETS:
        for k in th["thresholds"]:
            er = _r(runs, "rls", n)["median_epochs_to_threshold"][k]
            eb = _r(runs, "backprop", n)["median_epochs_to_threshold"][k]
            holds = None if not (np.isfinite(er) or np.isfinite(eb)) else bool(er < eb)
            out.append({"case": f"{n}, {k} threshold: RLS {fmt_epochs(er)}, backprop {fmt_epochs(eb)} epochs",
                        "holds": holds})
    return out


def rls_lower_early(runs: dict, th: dict) -> list[dict]:
    out = []
    for n in NETS:
        for e in _r(runs, "rls", n)["median_mse_after"]:
            mr, mb = _r(runs, "rls", n)["median_mse_after"][e], _r(runs, "backprop", n)["median_mse_after"][e]
            out.append({"case": f"{n}, after {e} epoch{'s' if e != '1' else ''}: RLS {mr:.3g}, backprop {mb:.3g}",
                        "holds": bool(mr < mb)})
    return out


def rls_smaller_final_error(runs: dict, th: dict) -> list[dict]:
    out = []
    for n in NETS:
        fr, fb = _r(runs, "rls", n)["median_final_mse"], _r(runs, "backprop", n)["median_final_mse"]
        finals_r, finals_b = _r(runs, "rls", n)["final_mse"], _r(runs, "backprop", n)["final_mse"]
        wins = sum(x < y for x, y in zip(finals_r, finals_b))
        out.append({"case": f"{n}: RLS {fr:.3g}, backprop {fb:.3g} (RLS smaller in {wins}/{len(finals_r)} "
                            f"initialisations)", "holds": bool(fr < fb)})
    return out


def four_layer_better(runs: dict, th: dict) -> list[dict]:
    out = []
    for a in ALGORITHMS:
        f3, f4 = _r(runs, a, "3-layer")["median_final_mse"], _r(runs, a, "4-layer")["median_final_mse"]
        out.append({"case": f"{LABEL[a]}: 4-layer {f4:.3g}, 3-layer {f3:.3g}", "holds": bool(f4 < f3)})
    return out


CHECKS = {"rls_faster": rls_faster, "rls_lower_early": rls_lower_early,
          "rls_smaller_final_error": rls_smaller_final_error, "four_layer_better": four_layer_better}


def _predicate(checks):
    return lambda runs, th: verdict([c["holds"] for c in checks(runs, th)])


CLAIMS = (
    Claim("rls_faster", "RLS learns faster: fewer epochs (median) to the coarse and to the fine threshold, "
          "both nets", LINE, _predicate(rls_faster), ("thresholds",), VERDICTS),
    Claim("rls_lower_early", "RLS is ahead early: lower median MSE after 1 and after 10 epochs, both nets", LINE,
          _predicate(rls_lower_early), ("early_epochs",), VERDICTS),
    Claim("rls_smaller_final_error", "RLS reaches a smaller final error (median final MSE), both nets", LINE,
          _predicate(rls_smaller_final_error), (), VERDICTS),
    Claim("four_layer_better", "the 4-layer net beats the 3-layer one (median final MSE), both algorithms",
          "the neural network with two hidden layers performs better than the neural network with one hidden "
          "layer only", _predicate(four_layer_better), (), VERDICTS),
)
BY_ID = {c.id: c for c in CLAIMS}


def holds(runs: dict, ledger) -> dict:
    """Every claim's checks on one task's runs, as a list of holds (True, False, None: undecided)."""
    return {c.id: [x["holds"] for x in CHECKS[c.id](runs, c.threshold_values(ledger))] for c in CLAIMS}


def judge(runs: dict, ledger) -> dict:
    """Every claim on one task's runs: its checks and its verdict (as ``summary.json`` stores them)."""
    out = {}
    for c in CLAIMS:
        th = c.threshold_values(ledger)
        checks = CHECKS[c.id](runs, th)
        out[c.id] = {"checks": checks, "verdict": c.judge(runs, ledger)}
    return out
