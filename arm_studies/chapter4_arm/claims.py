"""The claim of Sec. 4.5, fixed before the runs: on the mismatched start, under dnn, the joints
"closely follow" the reference after 0.2 s (OCR lines 5219-5221 of the seed), tested against the
ledger's ``closely`` fractions in the ledger's ``space``: per joint (the text's "joint outputs"), or
the end-effector error (the alternative reading)."""
from __future__ import annotations

from arm_studies.common.claims import Claim
from stanford_arm_sim.dh import ARM_JOINTS

from .readings import LEDGER

VERDICTS = ("confirmed", "partly confirmed", "not confirmed")


def criterion(ledger=LEDGER) -> str:
    """The claim's test, in words, under ``ledger``'s ``space`` and ``closely``."""
    space, closely = ledger.value("space"), ledger.value("closely")
    mx, rms = f"{100 * closely['max_fraction']:g} %", f"{100 * closely['rms_fraction']:g} %"
    if space == "end-effector":
        return (f"after t = 0.2 s, the maximum end-effector error is at most {mx} of the initial end-effector "
                f"mismatch and its RMS at most {rms} of it, with no saturated sample after 0.2 s; confirmed if "
                "all hold, partly confirmed if the RMS condition holds but not the others, not confirmed otherwise")
    return (f"after t = 0.2 s, for each joint, the maximum error is at most {mx} of that joint's initial mismatch "
            f"and its RMS at most {rms} of it, with no saturated sample of that joint after 0.2 s; confirmed if "
            "every joint meets all three, partly confirmed if at least one joint meets its RMS condition, not "
            "confirmed otherwise")


def _parts(m: dict, space: str) -> dict:
    """(initial mismatch, RMS after, max after, saturated samples after) of what ``space`` judges."""
    if space == "end-effector":
        return {"end effector": (m["initial_ee_error"], m["rms_ee_after"], m["max_ee_after"],
                                 m["saturated_samples_after"])}
    return {j: (m["initial_joint_error"][i], m["rms_joint_error_after"][i], m["max_joint_error_after"][i],
                m["saturated_samples_after_per_joint"][i]) for i, j in enumerate(ARM_JOINTS)}


def checks(m: dict, th: dict) -> dict:
    """The three conditions of :func:`criterion` on one run's metrics, per part (each joint, or the end
    effector), with their limits and the errors as fractions of the part's initial mismatch."""
    closely, finished = th["closely"], m["status"] == "finished"
    out = {}
    for part, (e0, rms, mx, sat) in _parts(m, th["space"]).items():
        out[part] = {"max_ok": finished and mx <= closely["max_fraction"] * e0,
                     "rms_ok": finished and rms <= closely["rms_fraction"] * e0, "no_saturation_after": sat == 0,
                     "max_limit": closely["max_fraction"] * e0, "rms_limit": closely["rms_fraction"] * e0,
                     "initial": e0, "rms": rms, "max": mx, "rms_fraction": rms / e0, "max_fraction": mx / e0}
    return out


def _closely(m: dict, th: dict) -> str:
    parts = checks(m, th).values()
    if all(c["max_ok"] and c["rms_ok"] and c["no_saturation_after"] for c in parts):
        return "confirmed"
    return "partly confirmed" if any(c["rms_ok"] for c in parts) else "not confirmed"


CLAIM = Claim("4.5", "the joint outputs closely follow the required patterns after the first 0.2 s",
              "After the first 0.2 seconds of the 2.4 second trajectory, the joint outputs closely follow the "
              "required patterns.", _closely, ("space", "closely"), VERDICTS)
CLAIMS = (CLAIM,)


def verdict(m: dict, ledger=LEDGER) -> dict:
    """The claim on one run's metrics: the verdict word, the space it is judged in and each part's conditions."""
    return {"verdict": CLAIM.judge(m, ledger), "space": ledger.value("space"),
            "parts": checks(m, CLAIM.threshold_values(ledger))}
