"""The composite task of Sec. 3.5.4 (Figs. 3.19-3.21) as one command.

::

    python -m arm_studies.composite --out docs/composite --report docs/composite_report.md

runs the 3.6 s ``composite`` scenario (mismatched start, coupling-rich motion, grasp at 2.4 s,
effective-inertia-rich motion, power failure at 3.0 s) with the in-process engine (the loop the ROS graph
runs) on the text's plant (DC motors, no dither) under control 1 only, control 2 only, the trained
classifier and the rule base, each with one selection for all joints (the text's reading; the classifier's
run is the headline, Figs. 3.20-3.21), the text's timeline as a fixed schedule, and switching at random (the
null model every verdict is measured against as well); the switched runs under the ledger's alternative
readings; then the probes (:mod:`.probes`). Writes into ``--out``:
``reference.png`` (Fig. 3.19 analogue), ``error.png`` (Figs. 3.20-3.21), ``switching.png``,
``metrics.json`` (every number of the page except the wall times) and the decisions of both supervised runs
(``decisions_<unit>.csv``, the format of ``arm_experiment``); ``--report`` writes the page.

Agreement of the classifier with the rule base is measured three ways: teacher forced on the data sets of
``arm_train_classifier`` (read from the weights file), closed loop on the classifier's own run (the rule base
deciding in parallel on the same samples, its decisions not applied: the run is the plain classifier run, bit
for bit, checked), and as the share of samples on which the two switched runs use the same variant.
Decision times are wall times of this machine (printed and on the page, never in ``metrics.json``).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from arm_studies.jsonable import finite
from rule_supervisor.classifier import load_document
from stanford_arm_sim.plant import FINISHED

from . import figures, probes, runs
from .claims import MIMICS, verdicts
from .readings import LEDGER
from .report import lt, mm, us, report_markdown

PROG = runs.PROG
COMMAND = f"{PROG} --out docs/composite --report docs/composite_report.md"


def _failure_time(log):
    off = np.nonzero(~np.asarray(log.power, dtype=bool))[0]
    return float(log.t[off[0]]) if off.size else None


def compute(weights=None, progress: bool = True, with_probes: bool = True, jobs: int | None = None,
            ledger=LEDGER) -> dict:
    """Every run and probe of the page; first the thresholds, from the training scenarios alone."""
    plant = runs.plant_of(ledger)
    check = runs.threshold_check()
    doc = load_document(weights)
    cls = runs.classifier_unit(doc, plant.control_period, ledger.value("classifier_selection"))
    done = runs.run_all(cls, plant, progress, ledger)
    logs = done["logs"]
    metrics = {label: runs.metrics_of(log, ledger) for label, log in logs.items()}
    switched = ("rule-switched", "classifier-switched")
    random = probes.random_probe(plant, metrics, ledger)
    held = doc["agreement"]["held_out"]
    candidate = check["evidence"]["candidate_parameter_thresholds"]
    result = {
        "command": COMMAND,
        "weights": str(Path(weights)) if weights else f"bundled {ledger.value('weights')}",
        "metrics": metrics,
        "random_switching": random,
        "verdicts": verdicts(metrics, random["median"], ledger),
        "mimics": {"verdict": MIMICS.judge(held["overall"], ledger),
                   "per_joint": {j: MIMICS.judge(v, ledger) for j, v in held["per_joint"].items()},
                   "per_scenario": {s: MIMICS.judge(v["overall"], ledger) for s, v in held["per_scenario"].items()},
                   "mimic_kappa": ledger.value("mimic_kappa")},
        "switch_times": {label: runs.switch_times(logs[label]) for label in switched},
        "closed_loop": runs.closed_loop_agreement(logs["classifier-switched"], done["shadow"]),
        "shadow_is_plain": done["shadow_is_plain"],
        "same_variant": runs.same_variant(logs["rule-switched"], logs["classifier-switched"]),
        "timeline_match": {label: float(np.mean(logs[label].variant[:-1]
                                                == runs.schedule_variant(logs[label].t[:-1], ledger)[:, None]))
                           for label in switched},
        "memory_share": runs.memory_share(doc, ledger),
        "thresholds": check,
        "rule_readings": runs.readings("rules", candidate, doc, progress, ledger),
        "classifier_readings": runs.readings("classifier", candidate, doc, progress, ledger),
        "power_failure_time": _failure_time(logs["control 1 only"]),
        "classifier": {k: doc[k] for k in ("command", "sizes", "inputs", "input_reading", "threshold", "output",
                                           "data", "agreement")}
        | {"training": {k: doc["training"][k] for k in ("algorithm", "seed", "epochs", "settings")}},
    }
    state = probes.state_classifier_study(plant, progress, ledger)
    result["state_classifier"] = state["result"]
    if with_probes:
        result["probes"] = probes.run_probes(plant, progress, jobs, ledger)
    return {"result": result, "logs": logs, "classifier": cls, "replay": done["replay"], "state_nets": state["nets"],
            "plant": plant}


def write(out: dict, folder: Path, report: Path | None, timing: dict | None, ledger=LEDGER) -> None:
    """The figures, the decisions, ``metrics.json`` and (``report``) the page."""
    from arm_graph.experiment import write_decisions_csv

    result, logs = out["result"], out["logs"]
    folder.mkdir(parents=True, exist_ok=True)
    figures.plot_reference(logs["classifier-switched"], folder / "reference.png", ledger)
    figures.plot_error(logs, folder / "error.png", ledger)
    figures.plot_switching(logs, folder / "switching.png", ledger)
    write_decisions_csv(logs["rule-switched"], folder / "decisions_rules.csv")
    write_decisions_csv(logs["classifier-switched"], folder / "decisions_classifier.csv")
    (folder / "metrics.json").write_text(json.dumps(finite(result), indent=1, allow_nan=False) + "\n")
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(report_markdown(result, folder, report, timing, ledger))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The composite task of Sec. 3.5.4 (Figs. 3.19-3.21): "
                                "fixed, rule-switched and classifier-switched control; agreement and decision time.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the figures and metrics.json")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--weights", type=Path, metavar="FILE", help="classifier weights (default: the bundled file)")
    p.add_argument("--timing-repeats", type=int, default=None, metavar="N",
                   help="repetitions of the decision-time replay (0: no timing; default: the ledger's, "
                   f"{LEDGER['timing_repeats'].value})")
    p.add_argument("--no-probes", action="store_true", help="skip the other-seed / back-propagation probes")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes of the probes")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    return p


def _summary(result: dict, timing: dict | None, ledger) -> None:
    after = ledger.value("after")
    for label, v in result["metrics"].items():
        print(f"{label:25s} RMS {mm(v['rms_ee_error'])} mm, after {after:g} s {mm(v['rms_ee_error_after'])} mm, "
              f"max {mm(v['max_ee_error'])} mm, learning time {lt(v['learning_time'])} s, "
              f"switches {v['switches']}")
    for v in result["verdicts"]:
        print(f"{v['run']} ({v['window']}): {v['verdict']}")
    print(f"the classifier closely mimics the rule base (held-out): {result['mimics']['verdict']}")
    for name, t in (timing or {}).items():
        print(f"decision time per sample, {name}: {us(t['median'])} (wall time; varies)")


def main(argv=None, ledger=LEDGER) -> int:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    try:
        out = compute(args.weights, progress=not args.quiet, with_probes=not args.no_probes, jobs=args.jobs,
                      ledger=ledger)
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    repeats = ledger.value("timing_repeats") if args.timing_repeats is None else args.timing_repeats
    timing = probes.timing(out, out["plant"], repeats, ledger) if repeats > 0 else None
    write(out, args.out, args.report, timing, ledger)
    if not args.quiet:
        _summary(out["result"], timing, ledger)
        print(f"{PROG}: done in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0 if all(v["status"] == FINISHED for v in out["result"]["metrics"].values()) else 1
