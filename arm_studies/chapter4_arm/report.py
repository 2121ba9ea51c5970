"""The Chapter 4 arm page: numbers formatted here, the prose in ``report.md.j2`` (and the hand-written
explanations in ``why_it_differs.md`` and ``why_lms_fails.md`` beside it)."""
from __future__ import annotations

import math
import os
from pathlib import Path

from arm_interfaces.yaml_io import load_json
from arm_studies.common.claims import sensitivity_table, verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.templates import render
from arm_studies.common.windows import common_window, window_note
from nn_controllers.dnn import DnnConfig, default_weights_file

from .claims import CLAIM, verdict
from .readings import LEDGER
from .runs import JOINTS


def _mm(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{1e3 * x:.2f}"


def _fmt(xs, unit="rad") -> str:
    return ", ".join(f"{x:.4f} {unit if i < 2 else unit.replace('rad', 'm')}" for i, x in enumerate(xs))


def _probes(doc: dict, main: str) -> dict:
    """Where the error peaks, how well the identified models predict along the run."""
    m, st = doc["runs"][main]["dnn"], doc["runs"][main]["dnn static"]
    train = load_json(default_weights_file(), "weights file")["joints"]
    rms_train = {kind: [math.sqrt(train[j]["training"][kind]["mse_after_training"]) for j in JOINTS]
                 for kind in ("dynamic", "static")}
    return {"rms_dyn": _fmt(m["prediction_rms_after"], "rad/s"),
            "rms_static": _fmt(st["prediction_rms_after"], "rad/s"),
            "train_dyn": _fmt(rms_train["dynamic"], "rad/s"), "train_static": _fmt(rms_train["static"], "rad/s"),
            "median_dyn": _fmt(m["prediction_median_after"], "rad/s"),
            "median_static": _fmt(st["prediction_median_after"], "rad/s"),
            "floor_dyn": m["floor_hits_per_joint"], "floor_static": st["floor_hits_per_joint"],
            "floor_percent": f"{100 * DnnConfig().psi_min / train['joint_3']['scaling']['psi_scale']:.0f}"}


def _comparison(runs: dict, scenarios, controllers) -> dict:
    rows = []
    for scenario in scenarios:
        cells = [f"{_mm(runs[scenario][c]['rms_ee_after'])} / {_mm(runs[scenario][c]['max_ee_after'])}"
                 f"{'' if runs[scenario][c]['status'] == 'finished' else '*'}" for c in controllers]
        rows.append([f"`{scenario}`"] + cells)
    best = {s: min(controllers, key=lambda c: runs[s][c]["rms_ee_after"] if runs[s][c]["status"] == "finished"
                   else math.inf) for s in scenarios}
    dnn_vs = {c: sum(runs[s]["dnn"]["rms_ee_after"] < runs[s][c]["rms_ee_after"] for s in scenarios)
              for c in controllers if c != "dnn"}
    return {"table": markdown_table(["scenario"] + [f"`{c}`" for c in controllers], rows),
            "best": ", ".join(f"`{s}` {best[s]}" for s in best),
            "dnn_vs": ", ".join(f"{c} on {k} of {len(scenarios)}" for c, k in dnn_vs.items()),
            "diagnostics": ", ".join(f"`{s}` {runs[s]['dnn']['floor_hits']} / {runs[s]['dnn']['equilibrium_failures']}"
                                     f" / {runs[s]['dnn']['held_commands']}" for s in scenarios)}


def _no_recurrence(doc: dict) -> dict:
    runs, nr = doc["runs"], doc["no_recurrence"]
    with_w = load_json(default_weights_file(), "weights file")["joints"]
    return {"command": nr["command"], "n": len(nr["runs"]),
            "training": ", ".join(f"{nr['training_mse'][j]:.2e}" for j in JOINTS),
            "training_with_w": ", ".join(f"{with_w[j]['training']['dynamic']['mse_after_training']:.2e}"
                                         for j in JOINTS),
            "cells": "; ".join(f"`{sc}` {_mm(nr['runs'][sc]['rms_ee_after'])} / {_mm(nr['runs'][sc]['max_ee_after'])}"
                               for sc in nr["runs"]),
            "better": sum(nr["runs"][sc]["rms_ee_after"] < runs[sc]["dnn"]["rms_ee_after"] for sc in nr["runs"]),
            "static_best": sum(runs[sc]["dnn static"]["rms_ee_after"] < min(runs[sc]["dnn"]["rms_ee_after"],
                                                                           nr["runs"][sc]["rms_ee_after"])
                               for sc in nr["runs"])}


def _sensitivity(doc: dict, sensitive) -> tuple[str, bool]:
    """The largest relative change of each controller's RMS error after 0.2 s over the scenarios, and where;
    whether the dynamical nets' change is large enough to name its likely cause."""
    runs, sens = doc["runs"], doc["sensitivity"]["runs"]

    def change(label):
        rel = {sc: abs(sens[sc][label]["rms_ee_after"] / runs[sc][label]["rms_ee_after"] - 1.0) for sc in sens}
        worst = max(rel, key=rel.get)
        return rel[worst], worst

    cells = []
    for label in sensitive:
        r, where = change(label)
        cells.append(f"{label} {100 * r:.2g} % (`{where}`)" if r > 0 else f"{label} 0 (bit-identical RMS)")
    return ", ".join(cells), change("dnn")[0] > 1e-3


def _online(runs: dict, main: str, probes) -> dict:
    off = runs[main]["dnn"]

    def compare(r):
        if r["status"] != "finished" or not r["rms_ee_after"] <= 10 * off["rms_ee_after"]:
            return f"fails (RMS after 0.2 s {_mm(r['rms_ee_after'])} mm, saturations {r['saturations']})"
        word = "lowers" if r["rms_ee_after"] < off["rms_ee_after"] else "raises"
        return f"{word} the RMS error after 0.2 s to {_mm(r['rms_ee_after'])} mm (from {_mm(off['rms_ee_after'])})"

    rows = [[label, r["status"], _mm(r["rms_ee_after"]), _mm(r["max_ee_after"]), r["saturations"], r["floor_hits"],
             r["equilibrium_failures"]] for label in ("dnn", "dnn static") + tuple(probes)
            for r in [runs[main][label]]]
    header = [f"run on `{main}`", "status", "RMS after 0.2 s (mm)", "max after 0.2 s (mm)", "saturations",
              "floor hits", "equilibrium failures"]
    names = list(probes)
    return {"probes": markdown_table(header, rows), "plain": compare(runs[main][names[0]]),
            "norm": compare(runs[main][names[1]]), "fast": compare(runs[main][names[2]])}


def _numbers(v: dict) -> str:
    """A verdict's errors after 0.2 s as percentages of each part's initial mismatch."""
    return "; ".join(f"{part.replace('_', ' ')} RMS {100 * c['rms_fraction']:.2f} %, "
                     f"max {100 * c['max_fraction']:.2f} %" for part, c in v["parts"].items()) + " of the initial mismatch"


def _joint_rows(doc: dict, main: str) -> str:
    """Each joint's numbers after 0.2 s under dnn and the static nets, against the limits of the text's reading."""
    rows = []
    for label, key in (("dnn", "verdict"), ("dnn static", "verdict_static")):
        m = doc["runs"][main][label]
        for i, (joint, c) in enumerate(doc[key]["parts"].items()):
            unit = "m" if i == 2 else "rad"
            rows.append([f"{label}, {joint}", f"{c['initial']:.4f} {unit}", f"{c['rms']:.5f} {unit}",
                         f"{100 * c['rms_fraction']:.2f} % ({'met' if c['rms_ok'] else 'not met'})",
                         f"{c['max']:.5f} {unit}",
                         f"{100 * c['max_fraction']:.2f} % ({'met' if c['max_ok'] else 'not met'})",
                         f"{m['time_of_max_joint_after'][i]:.2f}", m["saturated_samples_after_per_joint"][i]])
    return markdown_table(["run, joint", "initial mismatch", "RMS after 0.2 s", "RMS / mismatch", "max after 0.2 s",
                           "max / mismatch", "max at t (s)", "saturated samples after 0.2 s"], rows)


def _readings(doc: dict, main: str, probes, ledger) -> dict:
    """The claim under the text's reading (joint space, the bundled dnn, on-line learning off), under each
    alternative of the criterion's readings (``space``, ``closely``) and under the alternatives the study
    already runs on the claim's scenario: on-line learning on, the nudged start, W = 0."""
    runs = doc["runs"][main]
    text_label = "the text's reading: joint space, bundled nets, on-line learning off"
    judged = {text_label: (runs["dnn"], ledger)}
    judged.update({f"criterion: {label}": (runs["dnn"], alt) for label, alt in
                   ledger.one_at_a_time(("space", "closely"))[1:]})
    judged.update({f"online_learning: {label}": (runs[label], ledger) for label in probes if label.startswith("dnn +")})
    judged[f"start moved by {doc['sensitivity']['nudge']:g}"] = (doc["sensitivity"]["runs"][main]["dnn"], ledger)
    judged["nets without recurrence (W = 0)"] = (doc["no_recurrence"]["runs"][main], ledger)
    results = {label: verdict(m, led) for label, (m, led) in judged.items()}
    verdicts = {label: v["verdict"] for label, v in results.items()}
    numbers = {label: _numbers(v) for label, v in results.items()}
    windows = {label: tuple(doc["runs"][main][label]["window_s"]) for label in ("dnn", "dnn static")}
    return {"ledger": ledger.markdown(), "verdict_cell": verdict_cell(CLAIM, doc["verdict"]["verdict"], verdicts,
                                                                     reading="the text's reading, joint space"),
            "readings_table": sensitivity_table(verdicts, numbers), "joint_table": _joint_rows(doc, main),
            "window": window_note(common_window(windows), windows)}


def report(doc: dict, out: Path, path: Path, rel: str | None = None, ledger=LEDGER) -> str:
    """Write the page to ``path``; ``rel``: the figures' folder as the page links it (default: ``out``
    relative to the page's folder)."""
    rel = os.path.relpath(out, path.parent) if rel is None else rel
    main, controllers, probes = ledger.values("main", "controllers", "probes")
    scenarios = (main,) + tuple(doc["motions"])
    sensitivity, bistable = _sensitivity(doc, ledger.value("sensitive"))
    text = render(__file__, "report.md.j2", {"mm": _mm}, weights=ledger.value("weights"), criterion=doc["criterion"],
                  criterion_ee=doc["criterion_ee"], v=doc["verdict"], v_ee=doc["verdict_ee"]["parts"]["end effector"],
                  ee_verdict=doc["verdict_ee"]["verdict"], ee_static_verdict=doc["verdict_ee_static"]["verdict"],
                  m=doc["runs"][main]["dnn"], main=main, rel=rel,
                  static_verdict=doc["verdict_static"]["verdict"], met=lambda ok: "met" if ok else "not met",
                  p=_probes(doc, main), scenarios=scenarios, nr=_no_recurrence(doc),
                  nudge=doc["sensitivity"]["nudge"], sensitivity=sensitivity, bistable=bistable,
                  **_comparison(doc["runs"], scenarios, controllers), **_online(doc["runs"], main, probes),
                  **_readings(doc, main, probes, ledger))
    path.write_text(text)
    return text
