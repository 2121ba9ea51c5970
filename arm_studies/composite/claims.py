"""The claims of Sec. 3.5.4, fixed before the runs: the switched control beats both fixed controls (lower RMS
end-effector error, per window), and the net decides faster than the rule base (wall times)."""
from __future__ import annotations

import math

from arm_studies.common.claims import Claim

from .readings import LEDGER

BEATS, NOT_BEATS = "beats both", "does not beat both"
SWITCHED = ("rule-switched", "classifier-switched")


def windows(ledger=LEDGER) -> tuple[tuple[str, str], ...]:
    """(metric key, window label) of the two windows: the whole run and t >= ``after``."""
    return (("rms_ee_error", "whole run"), ("rms_ee_error_after", f"after {ledger.value('after'):g} s"))


def beats(value: float, fixed: dict, margin: float) -> list[str]:
    """The fixed controls whose RMS ``value`` is lower than by more than ``margin``."""
    return [f for f, v in fixed.items() if value < v - margin]


def _beats_both(m: dict, th: dict) -> str:
    """``m``: {"value": the switched run's RMS (inf if it did not finish), "fixed": {control: RMS}}."""
    return BEATS if len(beats(m["value"], m["fixed"], th["margin"])) == len(m["fixed"]) else NOT_BEATS


def _faster(m: dict, th: dict) -> str:
    return "faster" if m["ratio"] < th["faster"] else "not faster"


BEATS_BOTH = Claim("beats_both", "the switched control beats control 1 alone and control 2 alone (lower RMS "
                   "end-effector error)", "for both control 1 and control 2, which clearly establishes the "
                   "efficiency of the neu ral network-based implementation of the decentralized adaptive control "
                   "selection strategy", _beats_both, ("margin",), (BEATS, NOT_BEATS))
FASTER = Claim("faster", "the trained net selects the control more quickly than the rule base",
               "can perform the on-line selection of appropriate controls more quickly and with far",
               _faster, ("faster",), ("faster", "not faster"))
CLAIMS = (BEATS_BOTH, FASTER)


def verdicts(m: dict, ledger=LEDGER) -> list[dict]:
    """For each switched run (and the text's schedule): does it beat both fixed controls, per window?"""
    out = []
    fixed_runs, margin = ledger.value("fixed"), ledger.value("margin")
    for label in SWITCHED + ("dissertation's schedule",):
        for key, what in windows(ledger):
            fixed = {f: m[f][key] for f in fixed_runs}
            value = m[label][key] if m[label]["status"] == "finished" else math.inf
            out.append({"run": label, "window": what, "rms_ee_error": value, "fixed": fixed,
                        "beats_both": BEATS_BOTH.judge({"value": value, "fixed": fixed}, ledger) == BEATS,
                        "beats": beats(value, fixed, margin)})
    return out


def beats_word(value: float, fixed: dict, ledger=LEDGER) -> str:
    """The claim's verdict on one RMS against the fixed controls' (an alternative reading's row)."""
    return BEATS_BOTH.judge({"value": value, "fixed": fixed}, ledger)
