"""The claims of Sec. 3.5.4, fixed before the runs: the switched control beats both fixed controls and, in the
verdict itself, switching at random (lower RMS end-effector error, per window); the net closely mimics the rule
base (teacher forced, held-out scenarios, against always answering control 2); the net decides faster than the
rule base (wall times)."""
from __future__ import annotations

import math

from arm_studies.common.claims import Claim

from .readings import LEDGER

BEATS, BEATS_FIXED_ONLY, NOT_BEATS = ("beats both and random switching", "beats both, not random switching",
                                      "does not beat both")
SWITCHED = ("classifier-switched", "rule-switched")
RANDOM = "random switching (median)"


def windows(ledger=LEDGER) -> tuple[tuple[str, str], ...]:
    """(metric key, window label) of the two windows: the whole run and t >= ``after``."""
    return (("rms_ee_error", "whole run"), ("rms_ee_error_after", f"after {ledger.value('after'):g} s"))


def beats(value: float, fixed: dict, margin: float) -> list[str]:
    """The fixed controls whose RMS ``value`` is lower than by more than ``margin``."""
    return [f for f, v in fixed.items() if value < v - margin]


def _beats_both(m: dict, th: dict) -> str:
    """``m``: {"value": the switched run's RMS (inf if it did not finish), "fixed": {control: RMS},
    "random": the median RMS of the random-switching runs with the same settings}."""
    if len(beats(m["value"], m["fixed"], th["margin"])) != len(m["fixed"]):
        return NOT_BEATS
    return BEATS if m["value"] < m["random"] - th["margin"] else BEATS_FIXED_ONLY


def _mimics(m: dict, th: dict) -> str:
    """``m``: the held-out agreement statistics (``agreement``, ``always_control_2``, ``kappa``)."""
    if m["agreement"] <= m["always_control_2"]:
        return "not confirmed"
    return "confirmed" if m["kappa"] is not None and m["kappa"] >= th["mimic_kappa"] else "partly"


def _faster(m: dict, th: dict) -> str:
    return "faster" if m["ratio"] < th["faster"] else "not faster"


BEATS_BOTH = Claim("beats_both", "the switched control beats control 1 alone and control 2 alone (lower RMS "
                   "end-effector error), and switching at random too (the null model's median run)",
                   "for both control 1 and control 2, which clearly establishes the "
                   "efficiency of the neu ral network-based implementation of the decentralized adaptive control "
                   "selection strategy", _beats_both, ("margin",), (BEATS, BEATS_FIXED_ONLY, NOT_BEATS))
MIMICS = Claim("mimics", "on new scenarios the network's decisions closely mimic the rule base's (teacher forced: "
               "agreement above always answering control 2, Cohen's kappa of at least mimic_kappa)",
               "the neural network closely mimics the decisions made by the rule-based scheme.", _mimics,
               ("mimic_kappa",))
FASTER = Claim("faster", "the trained net selects the control more quickly than the rule base",
               "can perform the on-line selection of appropriate controls more quickly and with far",
               _faster, ("faster",), ("faster", "not faster"))
CLAIMS = (BEATS_BOTH, MIMICS, FASTER)


def verdicts(m: dict, random: dict, ledger=LEDGER) -> list[dict]:
    """For each switched run (and the text's schedule), per window: does it beat both fixed controls and the
    median random-switching run (``random``: {metric key: median RMS})? Then random switching's own row:
    does it beat both fixed controls?"""
    out = []
    fixed_runs, margin = ledger.value("fixed"), ledger.value("margin")
    for label in SWITCHED + ("dissertation's schedule", RANDOM):
        for key, what in windows(ledger):
            fixed = {f: m[f][key] for f in fixed_runs}
            if label == RANDOM:
                value, against = random[key], math.nan
            else:
                value = m[label][key] if m[label]["status"] == "finished" else math.inf
                against = random[key]
            word = BEATS_BOTH.judge({"value": value, "fixed": fixed, "random": against}, ledger)
            out.append({"run": label, "window": what, "rms_ee_error": value, "fixed": fixed, "random": against,
                        "verdict": word, "beats_both": word != NOT_BEATS, "beats_random": word == BEATS,
                        "beats": beats(value, fixed, margin)})
    return out


def beats_word(value: float, fixed: dict, random: float, ledger=LEDGER) -> str:
    """The claim's verdict on one RMS against the fixed controls' and random switching's (a reading's row)."""
    return BEATS_BOTH.judge({"value": value, "fixed": fixed, "random": random}, ledger)
