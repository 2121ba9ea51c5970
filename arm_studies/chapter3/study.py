"""The Chapter 3 comparison (Sec. 3.3-3.4.1, Figs. 3.5-3.10, Table 3.1) as one command.

::

    python -m arm_studies.chapter3 --out docs/chapter3 --report docs/chapter3_report.md

runs computed torque (10 % inertia error), PID and the decentralized MRAC on subsystem models 1, 2 and 3
("controls 1-3") on every Chapter 3 motion with the in-process engine (the closed loop the ROS graph runs), under
the text's reading and the ledger's alternative readings (:mod:`.readings`), then the probes (:mod:`.probes`),
and writes into ``--out`` ``table.md`` (Table 3.1 reproduced), ``metrics.json`` (the inputs, every run's
metrics, every verdict and probe) and ``<scenario>.png``; ``--report`` writes the page (:mod:`.report`). Every
verdict is computed from the measured metrics by the claims of :mod:`.claims`. Output is deterministic: no wall
times are written; ``--check`` compares a fresh run with the files.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

from tqdm import tqdm

from arm_graph.experiment import positive_number, with_duration
from arm_graph.sweep_study import metrics_or_raise, run_studies
from arm_interfaces.topics import controller_node_name
from arm_runtime.engine import controller_config
from arm_studies.common.check import check_fresh
from arm_studies.jsonable import finite
from nn_controllers.registry import controller_type
from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import FINISHED
from stanford_arm_sim.scenario import load_scenario

from . import probes as P
from .claims import evaluate_claims, settling_claim
from .figures import LABELS, plot_motion
from .readings import LEDGER
from .report import evidence, report_markdown, table_markdown, table_page
from .runs import clean_metrics, compact, converged, reading_of, run, scenario_of, settings_of, study_runs, touches

PROG = "python -m arm_studies.chapter3"
COMMAND = f"{PROG} --out docs/chapter3 --report docs/chapter3_report.md"


def _main_runs(scenarios, controllers, ledger, figures: Path | None, bar) -> dict:
    """The text's reading: every motion x controller, the figures, and what the probes read off the logs."""
    settings, adaptive = settings_of(ledger), ledger.value("adaptive")
    runs, windows, convergence, lt_times = [], {}, {c: [] for c in controllers if c in adaptive}, {}
    for scenario in scenarios:
        logs = {}
        for c in controllers:
            bar.set_postfix_str(f"{scenario.name}/{c}")
            log, recorders = run(scenario, c, settings, record=c in adaptive)
            runs.append(clean_metrics(log, scenario.name, c, settings["band"]))
            logs[c] = log
            if c in adaptive:
                runs[-1]["convergence_time"] = converged(recorders, settings, scenario.preamble)
                convergence[c].append(P.estimator_windows(recorders, settings["period"], ledger))
                lt_times.setdefault(scenario.name, {})[c] = P.learning_times(log, ledger.value("learning_bands"))
                w = P.event_windows(log, scenario, ledger)
                if w is not None:
                    windows.setdefault(scenario.name, {})[c] = w
            bar.update()
        if figures is not None:
            plot_motion(scenario, logs, figures, ledger)
    return {"runs": runs, "windows": windows, "convergence": convergence, "lt_times": lt_times}


def _readings(runs: list[dict], duration, ledger, workers, bar) -> dict:
    """Every reading's runs (those it does not change shared with the text's), claims and settling claim; the
    changed runs as study runs."""
    settings, out = settings_of(ledger), {}
    for key, label, changes in ledger.value("readings"):
        actuator, estimator_input = reading_of(settings, changes)
        changed = [i for i, m in enumerate(runs) if touches(settings, changes, m["controller"])]
        bar.set_postfix_str(f"{key}: {len(changed)} runs")
        work = study_runs([(runs[i]["scenario"], runs[i]["controller"]) for i in changed], duration, ledger,
                          changes=changes)
        fresh = dict(zip(changed, metrics_or_raise(run_studies(work, serial=not workers or workers == 1,
                                                               workers=workers))))
        bar.update(len(changed))
        out[key] = {"label": label, "estimator_input": estimator_input, "actuator": actuator,
                    "runs": [fresh[i] if i in fresh else compact(m) for i, m in enumerate(runs)]}
    for v in out.values():
        v["claims"] = evaluate_claims(v["runs"], ledger)
        v["settling"] = settling_claim(v["runs"], ledger)
    return out


def compute(scenarios, controllers, duration=None, ledger=LEDGER, probes: bool = True, progress: bool = True,
            figures: Path | None = None, workers: int | None = None) -> dict:
    """Run everything; return {"runs", "claims", "readings", "probes"} (and draw the figures into ``figures``)."""
    adaptive = [c for c in controllers if c in ledger.value("adaptive")]
    with tqdm(unit="run", file=sys.stderr, disable=not progress, desc=PROG) as bar:
        main = _main_runs(scenarios, controllers, ledger, figures, bar)
        runs = main["runs"]
        readings = _readings(runs, duration, ledger, workers, bar)
        result_probes = {}
        if probes and adaptive:
            bar.set_postfix_str("learning signal probes")
            result_probes["learning_window"] = P.window_probes(scenarios, adaptive, duration, ledger, workers)
        if probes:
            default = list(readings[ledger.value("probe_reading")]["runs"])
            settings = P.setting_probes(scenarios, controllers, default, ledger, bar.update)
            result_probes.update(default_runs=default, default_claims=evaluate_claims(default, ledger),
                                 settings=settings)
    if probes and adaptive:
        result_probes["learning_bands"] = P.band_probe(runs, main["lt_times"], ledger)
        result_probes["event_windows"] = main["windows"]
        result_probes["estimator_convergence"] = P.convergence_medians(main["convergence"])
    return {"runs": runs, "claims": evaluate_claims(runs, ledger), "readings": readings, "probes": result_probes}


def config_lines(controllers, joints) -> list[str]:
    """Each controller's configuration as its nodes get it (bundled parameter files)."""
    out = []
    names = joint_names(joints)
    for c in controllers:
        cls = controller_type(c)
        nodes = [controller_node_name(None)] if cls.centralized else [controller_node_name(n) for n in names]
        configs = {n: dataclasses.asdict(controller_config(c, n)) for n in nodes}
        distinct = list({json.dumps(v, sort_keys=True): v for v in configs.values()}.values())
        if len(distinct) == 1:
            out.append(f"- `{c}` ({LABELS.get(c, c)}): " + ", ".join(f"{k} = {v}" for k, v in distinct[0].items()))
        else:
            per = "; ".join(f"{n}: " + ", ".join(f"{k} = {v}" for k, v in cfg.items()) for n, cfg in configs.items())
            out.append(f"- `{c}` ({LABELS.get(c, c)}): {per}")
    return out


def _shortened(scenarios, controllers, args, ledger) -> str:
    """What a shortened configuration leaves out (empty for the full one)."""
    out = []
    if [s.name for s in scenarios] != list(LEDGER.value("scenarios")):
        out.append(f"motions {', '.join(s.name for s in scenarios)}")
    if controllers != list(LEDGER.value("controllers")):
        out.append(f"controllers {', '.join(controllers)}")
    if args.duration is not None:
        out.append(f"duration {args.duration:g} s")
    if ledger.value("band") != LEDGER.value("band"):
        out.append(f"band {1e3 * ledger.value('band'):g} mm")
    if args.no_probes:
        out.append("no probes")
    return "; ".join(out)


def produce(args, ledger, out: Path, page: Path | None, rel: str | None) -> dict:
    """Every run, then ``table.md``, ``metrics.json`` and the figures into ``out`` and the page into ``page``."""
    settings = settings_of(ledger)
    scenarios = [scenario_of(s, args.duration, settings) for s in args.scenario]
    controllers = list(dict.fromkeys(args.controller))
    out.mkdir(parents=True, exist_ok=True)
    result = compute(scenarios, controllers, args.duration, ledger, probes=not args.no_probes,
                     progress=not args.quiet and not args.check, figures=out, workers=args.workers)
    result["inputs"] = {
        "command": COMMAND, "scenarios": [s.name for s in scenarios], "controllers": controllers,
        "band": ledger.value("band"), "control_period": settings["period"],
        "integration_step": settings["integration_step"], "duration_override": args.duration,
        "shortened": _shortened(scenarios, controllers, args, ledger),
        "controller_config": config_lines(controllers, scenarios[0].joints if scenarios else 3),
        "zoom": {s.name: dict(zip(("t0", "t1", "what"), P.zoom_interval(s, ledger))) for s in scenarios},
    }
    result = {k: result[k] for k in ("inputs", "claims", "readings", "runs", "probes")}
    (out / "table.md").write_text(table_page(result["runs"], ledger, COMMAND))
    (out / "metrics.json").write_text(json.dumps(finite(result), indent=1, allow_nan=False) + "\n")
    if page is not None:
        page.parent.mkdir(parents=True, exist_ok=True)
        page.write_text(report_markdown(result, rel, ledger))
    return result


def workers_count(text: str) -> int:
    """``--workers``: a whole number of at least 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"a whole number of workers >= 1, got {text!r}")
    return n


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The Chapter 3 comparison (Sec. 3.3, Table 3.1): runs, "
                                "table, figures, metrics and the report page with computed verdicts.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="folder for table.md, metrics.json and the figures (created if missing)")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--scenario", nargs="+", default=list(LEDGER.value("scenarios")), metavar="NAME",
                   help="motions (default: every Chapter 3 motion)")
    p.add_argument("--controller", nargs="+", default=list(LEDGER.value("controllers")), metavar="NAME",
                   help="controllers (default: %(default)s)")
    p.add_argument("--duration", type=positive_number, metavar="SECONDS", help="shorten every run (tests)")
    p.add_argument("--band", type=positive_number, default=LEDGER.value("band"), metavar="METERS",
                   help="learning-time band on the end-effector error (default %(default)s)")
    p.add_argument("--no-probes", action="store_true", help="skip the probe runs")
    p.add_argument("--workers", type=workers_count, default=None, metavar="N",
                   help="run the alternative readings and the learning-signal probes on N Dask workers "
                   "(default: serially; the numbers are the same)")
    p.add_argument("--check", action="store_true", help="write nothing: regenerate in a temporary folder and "
                   "compare byte for byte with the files in --out and --report (exit 1 if any differs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    return p


def main(argv=None, ledger=LEDGER) -> int:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    if args.out.exists() and not args.out.is_dir():
        print(f"{PROG}: error: --out {args.out} exists and is not a folder", file=sys.stderr)
        return 2
    if args.band != ledger.value("band"):
        ledger = ledger.replaced(band=args.band)
    try:
        for s in args.scenario:
            with_duration(load_scenario(s), args.duration, ledger.value("period"))
        for c in args.controller:
            controller_type(c)
        if args.check:
            return check_fresh(PROG, lambda folder, page, rel: produce(args, ledger, folder, page, rel),
                               args.out, args.report, args.quiet)
        rel = None if args.report is None else \
            Path(os.path.relpath(args.out.resolve(), args.report.resolve().parent)).as_posix()
        result = produce(args, ledger, args.out, args.report, rel)
    except (ValueError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(table_markdown(result["runs"], ledger), end="")
        for c in result["claims"]:
            print(f"({c['claim']}) {c['verdict']}: {evidence(c, ledger)}")
        print(f"{PROG}: {len(result['runs'])} runs (+ probes) in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0 if all(m["status"] == FINISHED for m in result["runs"]) else 1
