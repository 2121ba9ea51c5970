"""The Chapter 5 reproduction (Sec. 5.3-5.5, Figs. 5.3-5.5, 5.10-5.17) as one command.

::

    python -m arm_studies.chapter5 --out docs/chapter5 --report docs/chapter5_report.md

runs the sliding-mode law ``vsc`` (:mod:`nn_controllers.vsc`) with the in-process engine and the
simplified second-order system of (5.13) (:mod:`.runs`, every setting from :mod:`.readings`), and
writes into ``--out`` the figures and ``metrics.json`` (every run's numbers, every verdict, every
probe); ``--report`` writes the page (:mod:`.report`). Every verdict is computed from the measured
numbers by the claims of :mod:`.claims`. Output is deterministic: no wall times are written;
``--check`` compares a fresh run with the files.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from arm_graph.sweep_study import metrics_or_raise, run_studies
from arm_interfaces.yaml_io import load_json
from arm_studies.common.check import check_fresh
from arm_studies.common.windows import common_window
from nn_controllers.vsc_bound import line_gain
from nn_controllers.p_network import bundled_path

from . import figures as F
from .claims import CLAIMS, evaluate
from .readings import ADAPTIVE_ROWS, ALL_NN_ROW, BUNDLED_STAGE, LEDGER
from .report import COMMAND, PROG, report
from .runs import (after_reaching, chosen, exact_rows, disturbance_probe, identification_replay, line_gains, nn_p_against_oracle,
                   rows, run, schedule_end_probe, simple, simple_schedules, stage_rows, theorem_grid,
                   training_residual_autocorrelation, vsc_metrics)
from .training import specialized_lr_runs, trainer_settings


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def _simplified(out: Path, ledger) -> dict:
    sim, grid, end_probe = simple_schedules(ledger), theorem_grid(ledger), schedule_end_probe(ledger)
    chosen_k = {str(rho): {str(e): {"k": chosen(rho, e, ledger).k, "dT": chosen(rho, e, ledger).dT}
                           for e in ledger.value("shares")} for rho in ledger.value("rho_55")}
    F.fig_5_3(sim, out / "fig5_3.png", ledger)
    F.fig_5_4(out / "fig5_4.png", ledger)
    F.fig_5_5(sim, out / "fig5_5.png", ledger)
    return {"sim": sim, "grid": grid, "end_probe": end_probe, "chosen": chosen_k}


def _arm_tasks(out: Path, ledger) -> tuple[dict, dict]:
    """The four tasks of Sec. 5.5.2 and the comparison row; their metrics and their runs."""
    _, nn_p, all_nn = ADAPTIVE_ROWS
    runs, task_rows, load_t, track_t = {}, rows(ledger), ledger.value("load_event"), ledger.value("tracking_event")
    runs["regulation"] = {k: run("vsc_regulation", "vsc", v, ledger) for k, v in task_rows["regulation"].items()}
    reg = {k: vsc_metrics(*r, ledger=ledger) for k, r in runs["regulation"].items()}
    F.fig_phase(runs["regulation"], 2, out / "fig5_10_phase_joint3.png", "Fig. 5.10: joint 3 phase plane (regulation)",
                [("p=5, c=1", "p=5, c=5"), ("p=1, c=1", "p=1, c=5"), ("adaptive",)])
    F.fig_errors(runs["regulation"], out / "fig5_11_errors.png", "Fig. 5.11a: end-effector error, regulation",
                 ledger=ledger)
    F.fig_velocity(runs["regulation"]["adaptive"][0], out / "fig5_11b_velocity.png",
                   "Fig. 5.11b: velocity errors, adaptive")

    runs["load"] = {k: run("vsc_regulation_load", "vsc", v, ledger) for k, v in task_rows["load"].items()}
    load = {k: vsc_metrics(*r, event_time=load_t, ledger=ledger) for k, r in runs["load"].items()}
    F.fig_phase(runs["load"], 2, out / "fig5_12_load_phase.png",
                "Fig. 5.12: joint 3 phase plane, 5.4 kg load at t = 2 s: before / after NN training",
                [("p=5, c=5", "p=1, c=5", "adaptive"), (nn_p, all_nn)])
    F.fig_errors(runs["load"], out / "fig5_12_errors.png", "End-effector error, regulation with the load at t = 2 s",
                 event=load_t, ledger=ledger)

    runs["following"] = {k: run("vsc_model_following", "vsc", v, ledger) for k, v in task_rows["following"].items()}
    fol = {k: vsc_metrics(*r, ledger=ledger) for k, r in runs["following"].items()}
    for k, (log, _) in runs["following"].items():
        fol[k]["after_reaching"] = after_reaching(log, fol[k]["reached"] or 0.0, ledger)
    F.fig_errors(runs["following"], out / "fig5_13_errors.png",
                 "Fig. 5.13: end-effector error, model following (5.26)", ledger=ledger)
    F.fig_phase(runs["following"], 2, out / "fig5_14_phase.png", "Fig. 5.14: joint 3 phase plane, model following",
                [tuple(ledger.value("following")), ADAPTIVE_ROWS])

    tr_runs = {k: run("vsc_tracking", "vsc", v, ledger) for k, v in task_rows["tracking"].items()}
    for c in ledger.value("comparison"):
        tr_runs[c] = run("vsc_tracking", c, ledger=ledger)
    windows = tracking_windows(tr_runs, ledger)
    tr = {k: vsc_metrics(*r, event_time=track_t, ledger=ledger, windows=windows) for k, r in tr_runs.items()}
    start = tr[all_nn]["reached"] or 0.0      # controllers without s: from the NN_a/NN_b run's reaching
    for k, (log, _) in tr_runs.items():
        own = (tr[k]["reached"] or 0.0) if "reached" in tr[k] else start
        tr[k]["after_reaching"] = after_reaching(log, own, ledger)
    runs["tracking"] = tr_runs
    F.fig_errors(tr_runs, out / "fig5_16_errors.png", "Fig. 5.16: end-effector error, tracking (load at 0.6 s)",
                 event=track_t, ledger=ledger)
    F.fig_phase(tr_runs, 2, out / "fig5_17_phase.png", "Fig. 5.17: joint 3 phase plane, tracking",
                [tuple(ledger.value("tracking")), ADAPTIVE_ROWS])
    return {"regulation": reg, "load": load, "following": fol, "tracking": tr}, runs


def _networks(out: Path, ledger) -> tuple[dict, dict]:
    from nn_controllers.vsc_identifiers import bundled_path as ab_path

    meta = load_json(bundled_path(), "NN_p weights file")["meta"]
    F.fig_learning(meta, out / "nn_p_learning.png")
    id_meta = load_json(ab_path(ledger.value("id_inputs")), "NN_a/NN_b weights file")["meta"]
    F.fig_id_learning(id_meta, out / "nn_ab_learning.png")
    replay = identification_replay(ledger)
    F.fig_5_7(replay, out / "fig5_7_identification.png")
    series = ("t", "measured", "predicted", "b_nn", "b_model")
    identification = {"meta": id_meta, "replay": {j: {k: v for k, v in r.items() if k not in series}
                                                   for j, r in replay.items()}}
    return identification, meta


def tracking_windows(tr_runs: dict, ledger) -> dict:
    """T1/T2's windows (the ``windows`` reading), each the common window of every row's own (s)."""
    after, whole = ledger.value("windows")
    event = ledger.value("tracking_event")
    ends = {k: float(log.t[-1]) for k, (log, _) in tr_runs.items()}
    return {after: common_window({k: (event, e) for k, e in ends.items()}),
            whole: common_window({k: (0.0, e) for k, e in ends.items()})}


def _probes(runs: dict, ledger) -> dict:
    windows = ledger.value("disturbance_windows")
    dist = []
    for name, r, key in (("regulation + load, adaptive", runs["load"]["adaptive"], "load"),
                         ("tracking, adaptive", runs["tracking"]["adaptive"], "tracking")):
        for t0, t1 in windows[key]:
            dist.append({"run": name, "window": f"[{t0:g}, {t1:g}) s",
                         "joints": disturbance_probe(r[1], t0, t1, ledger)})
    return {"disturbance": dist}


def probe_gains(runs: dict, ledger) -> dict:
    """The ``probe`` reading of p_line: per joint the 95th percentile of |v| the disturbance probe measures
    after the event on the text reading's adaptive run of the same task, as a gain (vsc_bound.line_gain)."""
    out = dict(ledger.value("p_line"))
    lo, hi = ledger.value("p_small"), ledger.value("p_max")
    for task, event, scen in (("load", ledger.value("load_event"), "vsc_regulation_load"),
                              ("tracking", ledger.value("tracking_event"), "vsc_tracking")):
        log, recs = runs[task]["adaptive"]
        probe = disturbance_probe(recs, event, float(log.t[-1]), ledger)
        out[task] = tuple(line_gain(j["p95_v"], lo, hi) for j in probe)
    return out


def _sensitivity_runs(tasks: dict, runs: dict, ledger) -> dict:
    """L1, T1, T2 under each alternative reading of p_line (the adaptive rows rerun with it) and T1, T2 in each
    common window: ``reading label -> {"p_line": gains, "load": metrics, "tracking": metrics, "verdicts"}``."""
    after, whole = ledger.value("windows")
    windows = tracking_windows(runs["tracking"], ledger)
    out = {}
    for alt in (ledger.value("p_line"),) + ledger["p_line"].alternatives:
        if alt == "probe":
            book, label = ledger.replaced(p_line=probe_gains(runs, ledger)), "p_line: probe"
        elif isinstance(alt, dict):
            book, label = ledger, "p_line: derived from (5.10)"
        else:
            book, label = ledger.replaced(p_line=alt), f"p_line = {alt:g}"
        task_rows = rows(book)
        load, tr = dict(tasks["load"]), dict(tasks["tracking"])
        if book is not ledger:
            for row in ADAPTIVE_ROWS:
                load[row] = vsc_metrics(*run("vsc_regulation_load", "vsc", task_rows["load"][row], ledger),
                                        event_time=ledger.value("load_event"), ledger=ledger)
                tr[row] = vsc_metrics(*run("vsc_tracking", "vsc", task_rows["tracking"][row], ledger),
                                      event_time=ledger.value("tracking_event"), ledger=ledger, windows=windows)
        gains = {t: line_gains(t, book) for t in ("load", "tracking")}
        for window in (after, whole):
            verdicts = {"L1": evaluate("L1", load, ledger)["verdict"],
                        "T1": evaluate("T1", tr, ledger, window=window)["verdict"],
                        "T2": evaluate("T2", tr, ledger, window=window)["verdict"]}
            numbers = {"load": {r: load[r]["max_ee_after_event"] for r in ADAPTIVE_ROWS},
                       "tracking": {r: tr[r]["windows"][window] for r in ADAPTIVE_ROWS}}
            out[f"{label}; {window}"] = {"p_line": gains, "verdicts": verdicts, "numbers": numbers}
    return out


# The readings judged one at a time with each alternative, and the claims each can change.
ONE_AT_A_TIME = {"k_53": ("S1",), "lam1": ("T1", "T2"), "lam_per_slope": ("T1", "T2"),
                 "c_max": ("R1", "R2", "R3", "L1", "M2", "T1", "T2"),
                 "reach_gain": ("R1", "R2", "R3", "L1", "M2", "T1", "T2"), "ab_nn_p": ("L1", "M2", "T1", "T2"),
                 "id_inputs": ("L1", "M2", "T1", "T2"),
                 "nn_p_network": ("L1", "M2", "T1", "T2")}
CLAIM_TASKS = {"R1": "regulation", "R2": "regulation", "R3": "regulation", "L1": "load", "M2": "following",
               "T1": "tracking", "T2": "tracking"}


def _rerun(task: str, book, ledger, windows) -> dict:
    """The adaptive rows of ``task`` under the alternative ledger ``book``, measured as the study's own are."""
    scen = {"regulation": "vsc_regulation", "load": "vsc_regulation_load", "following": "vsc_model_following",
            "tracking": "vsc_tracking"}[task]
    event = {"load": ledger.value("load_event"), "tracking": ledger.value("tracking_event")}.get(task)
    out = {}
    for row, over in rows(book)[task].items():
        if row not in ADAPTIVE_ROWS:
            continue
        log, recs = run(scen, "vsc", over, ledger)
        m = vsc_metrics(log, recs, event_time=event, ledger=ledger, windows=windows if task == "tracking" else None)
        if task == "following":
            m["after_reaching"] = after_reaching(log, m["reached"] or 0.0, ledger)
        out[row] = m
    return out


def _one_at_a_time(s: dict, tasks: dict, runs: dict, ledger) -> dict:
    """Each alternative of the ONE_AT_A_TIME readings alone: ``label -> {claim: verdict}`` for the claims it
    can change (the runs those claims rest on rerun with it)."""
    windows = tracking_windows(runs["tracking"], ledger)
    out = {}
    for name, claim_ids in ONE_AT_A_TIME.items():
        for alt in ledger[name].alternatives:
            book = ledger.replaced(**{name: alt})
            label = f"{name} = {alt:g}" if isinstance(alt, (int, float)) else f"{name} = {alt}"
            redone = {t: {**tasks[t], **_rerun(t, book, ledger, windows)}
                      for t in sorted({CLAIM_TASKS[c] for c in claim_ids if c in CLAIM_TASKS})}
            verdicts = {}
            for cid in claim_ids:
                measured = s["sim"] if cid == "S1" else redone[CLAIM_TASKS[cid]]
                verdicts[cid] = evaluate(cid, measured, book)["verdict"]
            out[label] = verdicts
    return out


STAGE_TASKS = (("load", "vsc_regulation_load"), ("tracking", "vsc_tracking"), ("following", "vsc_model_following"))
FIXED_FOLLOWING = "following, fixed line"    # M1: the constant slope c = 2.2 with NN_p at each stage


def _stage_metrics(task: str, stage_runs: dict, ledger) -> dict:
    """The metrics of one task's stage rows, in the common windows of those rows (tracking: after the grasp and
    the whole run; the other tasks: the whole run)."""
    event = {"load": ledger.value("load_event"), "tracking": ledger.value("tracking_event")}.get(task)
    ends = {k: float(log.t[-1]) for k, (log, _) in stage_runs.items()}
    windows = (tracking_windows(stage_runs, ledger) if task == "tracking" else
               {"whole run": common_window({k: (0.0, e) for k, e in ends.items()})})
    return {k: vsc_metrics(*r, event_time=event, ledger=ledger, windows=windows) for k, r in stage_runs.items()}


def _nn_p_stages(runs: dict, ledger) -> dict:
    """NN_p at each training stage and its oracle on the three tasks, with the model-based adaptive row (before
    NN training) of each: ``task -> label -> metrics``; the tracking rows in its common windows, model following
    over the whole run (one window for every row); and each stage against the oracle on the oracle's inputs."""
    out = {}
    for task, scen in STAGE_TASKS:
        stage_runs = {"adaptive": runs[task]["adaptive"]}
        stage_runs.update({k: run(scen, "vsc", v, ledger) for k, v in stage_rows(task, ledger).items()})
        out[task] = _stage_metrics(task, stage_runs, ledger)
    fixed = next(iter(ledger.value("following")))
    fol = {fixed: runs["following"][fixed]}
    fol.update({k: run("vsc_model_following", "vsc", v, ledger)
                for k, v in stage_rows("following", ledger, base=fixed).items()})
    whole = {"whole run": common_window({k: (0.0, float(log.t[-1])) for k, (log, _) in fol.items()})}
    out[FIXED_FOLLOWING] = {k: vsc_metrics(*r, ledger=ledger, windows=whole) for k, r in fol.items()}
    out["against_oracle"] = {task: nn_p_against_oracle(task, scen, ledger) for task, scen in STAGE_TASKS}
    out["training_r_autocorrelation"] = training_residual_autocorrelation(ledger)
    return out


def _stage_keys(ledger) -> list[str]:
    """The stage rows specialized learning made (those an alternative ``specialized_lr`` retrains)."""
    return [label for label, k in ledger.value("nn_stages").items() if k > 0] + [BUNDLED_STAGE]


def _retrained(overrides: dict, files: dict, ledger) -> dict:
    """The stage rows (``label -> vsc overrides``) that specialized learning made, with the weights of ``files``
    (``pass<k>``, ``bundled``) in place of the bundled ones."""
    passes = {label: f"pass{k}" for label, k in ledger.value("nn_stages").items() if k > 0}
    passes[BUNDLED_STAGE] = "bundled"
    return {label: {**over, "nn_weights": files[passes[label]]} for label, over in overrides.items() if label in passes}


def _specialized_lr(tasks: dict, runs: dict, stages: dict, ledger) -> dict:
    """Each alternative of ``specialized_lr``: NN_p and the NN_p of the NN_a/NN_b rows trained with it (train_vsc
    through the sweep runner, :func:`.runs.train_nn_p`), the stage rows of every task and the NN_a/NN_b rows rerun
    with them; ``label -> {"stages": {task: {row: metrics}}, "ab": {task: metrics}, "verdicts": {claim: verdict}}``
    for the claims that rest on the static MLP (L1, M1, M2, T1, T2, T3)."""
    import tempfile

    results = metrics_or_raise(run_studies(specialized_lr_runs(ledger), serial=True))
    fixed, windows = next(iter(ledger.value("following"))), tracking_windows(runs["tracking"], ledger)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for lr, result in zip(ledger["specialized_lr"].alternatives, results):
            files = {}
            for name, body in result["weights"].items():
                files[name] = str(Path(d) / f"{name}.json")
                Path(files[name]).write_text(body)
            st = {}
            for task, scen in STAGE_TASKS:
                fresh = {k: run(scen, "vsc", v, ledger) for k, v in _retrained(stage_rows(task, ledger), files,
                                                                                 ledger).items()}
                st[task] = {**stages[task], **_stage_metrics(task, fresh, ledger)}
            fresh = {k: run("vsc_model_following", "vsc", v, ledger)
                     for k, v in _retrained(stage_rows("following", ledger, base=fixed), files, ledger).items()}
            st[FIXED_FOLLOWING] = {**stages[FIXED_FOLLOWING], **_stage_metrics("following", fresh, ledger)}
            redone = {}
            for task, scen in STAGE_TASKS:
                event = {"load": ledger.value("load_event"), "tracking": ledger.value("tracking_event")}.get(task)
                log, recs = run(scen, "vsc", {**rows(ledger)[task][ALL_NN_ROW], "nn_weights": files["ab"]}, ledger)
                m = vsc_metrics(log, recs, event_time=event, ledger=ledger,
                                windows=windows if task == "tracking" else None)
                if task == "following":
                    m["after_reaching"] = after_reaching(log, m["reached"] or 0.0, ledger)
                redone[task] = {**tasks[task], ALL_NN_ROW: m}
            book = ledger.replaced(specialized_lr=lr)
            verdicts = {"L1": evaluate("L1", redone["load"], book)["verdict"],
                        "M1": evaluate("M1", st[FIXED_FOLLOWING], book)["verdict"],
                        "M2": evaluate("M2", redone["following"], book)["verdict"],
                        "T1": evaluate("T1", redone["tracking"], book)["verdict"],
                        "T2": evaluate("T2", redone["tracking"], book)["verdict"],
                        "T3": evaluate("T3", st["tracking"], book)["verdict"]}
            out[f"specialized_lr = {lr:g}"] = {"stages": st, "ab": {t: m[ALL_NN_ROW] for t, m in redone.items()},
                                              "verdicts": verdicts}
    return out


def compute(out: Path, ledger=LEDGER) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    s = _simplified(out, ledger)
    tasks, runs = _arm_tasks(out, ledger)
    identification, meta = _networks(out, ledger)
    probes = {**_probes(runs, ledger), "schedule_end": s["end_probe"]}
    sensitivity = _sensitivity_runs(tasks, runs, ledger)
    one_at_a_time = _one_at_a_time(s, tasks, runs, ledger)
    trainer = trainer_settings(ledger)
    stages = _nn_p_stages(runs, ledger)
    step = _specialized_lr(tasks, runs, stages, ledger)
    one_at_a_time.update({label: v["verdicts"] for label, v in step.items()})
    exact = {task: vsc_metrics(*run(scen, "vsc", over, ledger), ledger=ledger)
             for task, (scen, over) in exact_rows(ledger).items()}
    res = {"command": COMMAND, "simple": {"settings": simple(ledger), "theorem_5_2": s["grid"],
                                          "schedules": {str(k): v for k, v in s["sim"].items()}},
           "chosen": s["chosen"], "identification": identification, **tasks,
           "nn_p": {k: meta[k] for k in ("sizes", "general_epochs", "general_lr", "samples", "specialized_passes",
                                         "specialized_lr", "curves")},
           "nn_p_dyn": {k: v for k, v in load_json(bundled_path().with_name("vsc_nn_p_dyn.json"),
                                                   "NN_p weights file")["meta"].items()
                        if k in ("sizes", "general_epochs", "general_lr", "specialized_passes", "specialized_lr",
                                 "curves")},
           "probes": probes, "sensitivity": sensitivity, "one_at_a_time": one_at_a_time, "nn_p_stages": stages, "exact": exact, "trainer": trainer,
           "specialized_lr": {k: {"verdicts": v["verdicts"], "stages": {t: {r: v["stages"][t][r] for r in
                                                                            _stage_keys(ledger)}
                                                                        for t in v["stages"]}, "ab": v["ab"]}
                              for k, v in step.items()}, "p_line": {t: line_gains(t, ledger) for t in rows(ledger)}}
    measured = {"S1": s["sim"], "S2": s["sim"], "S3": s["grid"], "S4": s["end_probe"],
                "R1": tasks["regulation"], "R2": tasks["regulation"], "R3": tasks["regulation"],
                "R4": tasks["regulation"], "L1": tasks["load"], "M1": stages[FIXED_FOLLOWING],
                "M2": tasks["following"], "T3": stages["tracking"], "N1": {t: tasks[t] for t in ("load", "tracking", "following")}, "E1": exact,
                "T1": tasks["tracking"], "T2": tasks["tracking"]}
    res["claims"] = [evaluate(c.id, measured[c.id], ledger) for c in CLAIMS]
    res = _jsonable(res)
    (out / "metrics.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    return res


def _figdir(out: Path, page: Path) -> str:
    """The figures' folder as the page links it: relative to the page's folder when inside it."""
    out, parent = out.resolve(), page.resolve().parent
    return out.relative_to(parent).as_posix() if out.is_relative_to(parent) else out.as_posix()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="The Chapter 5 reproduction: figures, metrics, report.")
    ap.add_argument("--out", required=True, help="folder for the figures and metrics.json")
    ap.add_argument("--report", default=None, help="write the report page (markdown) here")
    ap.add_argument("--check", action="store_true", help="write nothing: regenerate in a temporary folder and "
                    "compare byte for byte with the files in --out and --report (exit 1 if any differs)")
    ap.add_argument("--quiet", action="store_true", help="with --check: no line when everything is identical")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"{PROG}: --out {out} exists and is not a folder", file=sys.stderr)
        return 2
    if args.check:
        def produce(folder, page, rel):
            res = compute(folder)
            if page is not None:
                page.write_text(report(res, rel))
        return check_fresh(PROG, produce, out, None if args.report is None else Path(args.report), args.quiet)
    res = compute(out)
    if args.report:
        rep = Path(args.report)
        rep.write_text(report(res, _figdir(out, rep)))
    for c in res["claims"]:
        print(f"({c['id']}) {c['verdict']}: {c['numbers']}")
    return 0
