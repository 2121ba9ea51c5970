"""The claim of Sec. 4.5, fixed before the runs: on the mismatched start, under dnn, the joints
"closely follow" the reference after 0.2 s, tested against the ledger's ``closely`` fractions."""
from __future__ import annotations

from arm_studies.common.claims import Claim

from .readings import LEDGER

CRITERION = ("after t = 0.2 s, the maximum end-effector error is at most 10 % of the initial end-effector "
             "mismatch and its RMS at most 2 % of it, with no saturated sample after 0.2 s; "
             "confirmed if all hold, partly if the RMS condition holds but not the maximum, "
             "not confirmed otherwise")


def checks(m: dict, th: dict) -> dict:
    """The three conditions of :data:`CRITERION` on one run's metrics, and their limits."""
    closely, e0 = th["closely"], m["initial_ee_error"]
    max_ok = m["status"] == "finished" and m["max_ee_after"] <= closely["max_fraction"] * e0
    rms_ok = m["status"] == "finished" and m["rms_ee_after"] <= closely["rms_fraction"] * e0
    return {"max_ok": max_ok, "rms_ok": rms_ok, "no_saturation_after": m["saturated_samples_after"] == 0,
            "max_limit": closely["max_fraction"] * e0, "rms_limit": closely["rms_fraction"] * e0}


def _closely(m: dict, th: dict) -> str:
    c = checks(m, th)
    if c["max_ok"] and c["rms_ok"] and c["no_saturation_after"]:
        return "confirmed"
    return "partly" if c["rms_ok"] else "not confirmed"


CLAIM = Claim("4.5", "the joint outputs closely follow the required patterns after the first 0.2 s",
              "After the first 0.2 seconds of the 2.4 second trajectory, the joint outputs closely follow the "
              "required patterns.", _closely, ("closely",))
CLAIMS = (CLAIM,)


def verdict(m: dict, ledger=LEDGER) -> dict:
    """The claim on one run's metrics: the verdict word, the three conditions and their limits."""
    return {"verdict": CLAIM.judge(m, ledger), **checks(m, CLAIM.threshold_values(ledger))}
