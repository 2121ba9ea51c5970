"""The Chapter 3 statements beyond claims (a)-(d), each given a motion and a computed verdict:

* (e) Sec. 3.4.2: the rule base "is better than in the cases when either control 1 or control 2 is implemented
  throughout", on every Chapter 3 motion, with switching at random (the composite study's null model,
  :class:`arm_studies.composite.runs.RandomSwitching`) in the verdict itself, as the composite page judges it
  (:data:`arm_studies.composite.claims.BEATS_BOTH`);
* (f) Sec. 3.4.1(b) and Table 3.1's "both -> control 2" row: with coupling and convergence both of importance
  (the coupling motion begun cold, without the learning signal, from a mismatched start), control 2 beats
  control 1;
* (g) Sec. 3.4.1(c): control 1 beats control 2 after an acceleration discontinuity (the effective-inertia
  motion's at 0.85 s, where the text has control 2 deviate), over the ``event_transient`` after it.

Every setting from the ledger; the runs are the text's reading (DC motors, commanded input, no dither).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from arm_studies.composite.claims import BEATS, BEATS_BOTH, NOT_BEATS
from arm_studies.composite.runs import RandomSwitching, rules_unit
from stanford_arm_sim.metrics import ee_error
from stanford_arm_sim.plant import FINISHED
from stanford_arm_sim.scenario import Scenario, load_scenario

from .claims import STATEMENTS
from .readings import LEDGER
from .runs import run, settings_of


def _rms(log, t0: float = 0.0, t1: float = np.inf) -> float:
    """RMS end-effector error over [t0, t1); +inf for a run that did not finish (it counts as the worst)."""
    if log.status != FINISHED:
        return np.inf
    e = ee_error(log.position, log.ref_position)
    mask = (log.t >= t0 - 1e-9) & (log.t < t1 - 1e-9) & np.isfinite(e)
    return float(np.sqrt(np.mean(e[mask] ** 2)))


def _claim(key: str, cases: list[dict], extra: list[dict] | None = None, ledger=LEDGER) -> dict:
    claim = STATEMENTS[key]
    return {"claim": key, "statement": claim.statement, "verdict": claim.judge({"cases": cases}, ledger),
            "holds": sum(c["holds"] for c in cases), "cases": len(cases), "details": cases, "extra": extra or []}


def switching(scenarios, ledger=LEDGER) -> dict:
    """(e): per motion, the rule-switched run (starting on control 2) against control 1 alone, control 2 alone and
    the median of the random-switching runs, all with the same settings; and random switching's own row."""
    settings, rules, r = settings_of(ledger), ledger.value("rule_base"), ledger.value("random")
    period, cases, null = settings["period"], [], []
    for s in scenarios:
        fixed = {name: _rms(run(s, c, settings)[0]) for name, c in (("control 1 only", "mrac1"),
                                                                     ("control 2 only", "mrac2"))}
        unit = rules_unit(period, rules["selection"], rule_2=rules["rule_2"])
        value = _rms(run(s, rules["start"], settings, supervisor=unit)[0])
        randoms = [_rms(run(s, rules["start"], settings, supervisor=RandomSwitching(seed, r["p1"], r["dwell"]))[0])
                   for seed in r["seeds"]]
        median = float(np.median(randoms))
        word = BEATS_BOTH.judge({"value": value, "fixed": fixed, "random": median}, ledger)
        cases.append({"scenario": s.name, "holds": word == BEATS, "word": word, "rms_ee_error": value,
                      "fixed": fixed, "random": median, "random_runs": randoms})
        null.append({"scenario": s.name, "beats_both": BEATS_BOTH.judge(
            {"value": median, "fixed": fixed, "random": np.inf}, ledger) != NOT_BEATS})
    return dict(_claim("e", cases, ledger=ledger), random_beats_both=sum(n["beats_both"] for n in null),
                random_cases=len(null))


def both_motion(ledger=LEDGER, duration: float | None = None) -> Scenario:
    """(f)'s motion: ``both_motion``'s base motion without its learning signal, begun ``offset`` away from the
    reference (the estimators start cold on a coupling-rich motion)."""
    spec = ledger.value("both_motion")
    base = load_scenario(spec["base"])
    motion = dataclasses.replace(base, name=spec["name"], preamble=0.0,
                                 duration=base.duration - base.preamble,
                                 initial_position=base.initial_position + np.asarray(spec["offset"], dtype=float))
    if duration is not None:
        motion = dataclasses.replace(motion, duration=min(duration, motion.duration))
    return motion


def pair_case(log_1, log_2, name: str, winner: str, t0: float = 0.0, t1: float = np.inf) -> dict:
    """``winner`` (mrac1 or mrac2) has the lower RMS end-effector error over [t0, t1)."""
    rms = {"mrac1": _rms(log_1, t0, t1), "mrac2": _rms(log_2, t0, t1)}
    rival = "mrac2" if winner == "mrac1" else "mrac1"
    return {"scenario": name, "holds": rms[winner] < rms[rival], "winner": winner, "rival": rival,
            "window": [t0, None if t1 == np.inf else t1], "rms_ee_error": rms}


def both(ledger=LEDGER, duration: float | None = None) -> dict:
    """(f): control 2 beats control 1 on the coupling motion begun cold from a mismatched start (the whole run,
    and the first ``after`` seconds as an extra row)."""
    settings, motion = settings_of(ledger), both_motion(ledger, duration)
    logs = [run(motion, c, settings)[0] for c in ("mrac1", "mrac2")]
    early = ledger.value("both_motion")["early"]
    return _claim("f", [pair_case(*logs, motion.name, "mrac2")],
                  [pair_case(*logs, motion.name, "mrac2", 0.0, early)], ledger)


def discontinuity(scenarios, ledger=LEDGER) -> dict:
    """(g): control 1 beats control 2 over ``event_transient`` after each acceleration discontinuity of
    ``discontinuities`` (the text's instance first; the others are extra rows), on the motions run."""
    settings, transient, names = settings_of(ledger), ledger.value("event_transient"), {s.name: s for s in scenarios}
    rows = []
    for name, t in ledger.value("discontinuities"):
        if name in names and t < names[name].duration:
            logs = [run(names[name], c, settings)[0] for c in ("mrac1", "mrac2")]
            rows.append(pair_case(*logs, name, "mrac1", t, t + transient))
    stated = ledger.value("discontinuities")[0][0]
    return _claim("g", [r for r in rows if r["scenario"] == stated], [r for r in rows if r["scenario"] != stated],
                  ledger)


def statements(scenarios, controllers, duration=None, ledger=LEDGER) -> list[dict]:
    """(e), (f) and (g) when both fixed controls are among ``controllers`` (else none)."""
    if not {"mrac1", "mrac2"} <= set(controllers):
        return []
    return [switching(scenarios, ledger), both(ledger, duration), discontinuity(scenarios, ledger)]

