"""``arm_experiment``: batches of scenario x controller runs with the in-process engine.

Every run is :func:`.engine.build_controllers` + :func:`.engine.run_closed_loop`,
the closed loop the ROS graph runs, without ROS. A run leaves
``OUT/<scenario>/<controller>/run.csv`` (format in :mod:`.run_io`),
``metrics.json`` and ``plot.png``; the batch ends with ``OUT/summary.csv``,
``OUT/summary.md`` (also printed) and ``OUT/<scenario>/comparison.png``.

``--supervisor NAME`` (``rules``; see :mod:`rule_supervisor.registry`) lets a
decision unit switch the MRAC variant of every joint during each run (issue
4); only MRAC controllers can be supervised. A supervised run is written to
``OUT/<scenario>/<controller>+<supervisor>/``; its ``run.csv`` has one extra
column ``variant_<joint>`` per joint after the usual ones (the variant in force
at sample k), and ``decisions.csv`` lists every decision: ``k, joint, variant,
source, score, switch`` (decided on sample k, in force from k+1; ``switch`` is
1 if it changed the joint's variant; ``score`` empty for the rule base).

Exit status: 0 if every run finished, 1 if any run failed or diverged, 2 for
bad input (unknown names, bad numbers, unreadable parameter file).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import Scenario, load_scenario

from nn_controllers.registry import controller_names
from arm_runtime.engine import RunLog, build_controllers, run_closed_loop
from stanford_arm_sim.metrics import tracking_metrics
from .plotting import plot_comparison, plot_run
from .run_checks import (ALL, build_supervisor, check_changes, check_controllers, check_output_folder,  # noqa: F401
                         check_run, check_supervisor, resolve_controllers, resolve_scenarios, with_duration)
from .run_io import write_run_csv

PROG = "arm_experiment"
DEFAULT_BAND = 0.005  # m: the learning-time band on the end-effector error


def run_label(controller: str, supervisor=None) -> str:
    """The name a run is filed under: ``<controller>``, or ``<controller>+<supervisor>``."""
    if supervisor is None:
        return controller
    return f"{controller}+{supervisor if isinstance(supervisor, str) else supervisor.name}"


def run_one(scenario, controller: str, plant_config: PlantConfig | None = None, params_file=None,
            duration: float | None = None, changes=(), supervisor=None) -> RunLog:
    """One closed-loop run of ``scenario`` (a Scenario, or a name or path for
    :func:`load_scenario`) under the registered ``controller``, configured from
    ``params_file`` (None: the controller's bundled file) as its nodes would be;
    ``changes`` (:class:`ParameterChange`) reconfigure controllers mid-run;
    ``supervisor`` (a registered name such as ``rules``, or a Supervisor) switches
    the MRAC variants."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    config = (plant_config or PlantConfig()).validate()
    scenario = with_duration(scenario, duration, config.control_period)
    joints = joint_names(scenario.joints)
    controllers = build_controllers(controller, joints, config.control_period, params_file)
    return run_closed_loop(scenario, controllers, config, changes=tuple(changes),
                           supervisor=build_supervisor(supervisor, joints, config.control_period))


def run_metrics(log: RunLog, scenario: str, controller: str, band: float = DEFAULT_BAND,
                wall_time: float | None = None) -> dict:
    """The contents of ``metrics.json``: :func:`tracking_metrics` of the log plus
    the run's outcome and size.

    ``steps`` counts the control steps the plant completed (the planned number is
    ``planned_steps``); ``duration`` is the planned length of the run in seconds.
    """
    planned = len(log.t) - 1
    completed = int(np.all(np.isfinite(log.position), axis=1).sum()) - 1
    out = {
        "scenario": scenario,
        "controller": controller,
        "status": log.status,
        "message": log.message,
        "joint_names": list(log.joint_names),
        "control_period": log.period,
        "duration": round(planned * log.period, 9),
        "planned_steps": planned,
        "steps": completed,
        "wall_time": wall_time,
    }
    out.update(tracking_metrics(log.t, log.position, log.ref_position, log.saturations, band))
    out["limit_hits"] = [int(h) for h in log.limit_hits]
    return out


def _append_variant_columns(log: RunLog, path: Path) -> None:
    """Add ``variant_<joint>`` columns after the existing ones of a written run CSV."""
    lines = path.read_text().splitlines()
    extra = [",".join(f"variant_{j}" for j in log.joint_names)]
    extra += [",".join(str(int(v)) for v in row) for row in log.variant]
    if len(extra) != len(lines):
        raise ValueError(f"{path}: {len(lines)} lines, the variant log has {len(extra)}")
    path.write_text("".join(f"{a},{b}\n" for a, b in zip(lines, extra)))


def write_decisions_csv(log: RunLog, path) -> Path:
    """``decisions.csv``: one row per decision, ``k, joint, variant, source, score, switch``."""
    path = Path(path)
    index = {j: i for i, j in enumerate(log.joint_names)}
    with path.open("w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(["k", "joint", "variant", "source", "score", "switch"])
        for k, joint, variant, source, score in log.decisions:
            switch = k + 1 < len(log.variant) and log.variant[k, index[joint]] != log.variant[k + 1, index[joint]] \
                and log.variant[k + 1, index[joint]] == variant
            out.writerow([k, joint, variant, source, "" if score != score else float.__repr__(float(score)),
                          int(switch)])
    return path


def write_run(log: RunLog, folder, scenario: str, controller: str, *, band: float = DEFAULT_BAND,
              wall_time: float | None = None, supervised: bool = False, title: str | None = None) -> dict:
    """Write ``run.csv``, ``metrics.json`` and ``plot.png`` of one run into
    ``folder`` (created if missing) and return the metrics; a ``supervised`` run
    also gets the variant columns and ``decisions.csv``. ``title``: the plot's
    (default ``<scenario> / <controller>``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_run_csv(log, folder / "run.csv")
    if supervised:
        _append_variant_columns(log, folder / "run.csv")
        write_decisions_csv(log, folder / "decisions.csv")
    metrics = run_metrics(log, scenario, controller, band, wall_time)
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    title = (title or f"{scenario} / {controller}") + \
        ("" if log.status == FINISHED else f" - {log.status}: {log.message}")
    plot_run(log, folder / "plot.png", title=title, band=band)
    return metrics


def summary_rows(metrics: list[dict]) -> list[dict]:
    """One flat row per run for ``summary.csv`` (per-joint values in per-joint columns)."""
    rows = []
    for m in metrics:
        row = {"scenario": m["scenario"], "controller": m["controller"], "status": m["status"],
               "rms_ee_error": m["rms_ee_error"], "max_ee_error": m["max_ee_error"]}
        for key in ("rms_joint_error", "max_joint_error", "saturations", "limit_hits"):
            row.update({f"{key}_{j}": v for j, v in zip(m["joint_names"], m[key])})
        row.update(learning_time=m["learning_time"], steps=m["steps"], wall_time=m["wall_time"],
                   message=m["message"])
        rows.append(row)
    return rows


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def markdown_table(metrics: list[dict], labels: tuple[str, list] | None = None) -> str:
    """The summary as a markdown table, one line per run; ``labels`` = (heading, one
    label per run) adds a first column."""
    band = metrics[0]["learning_band"] if metrics else DEFAULT_BAND
    header = ([labels[0]] if labels else []) + ["scenario", "controller", "RMS ee error (mm)", "max ee error (mm)",
              "RMS joint errors (rad, rad, m)", f"learning time, {1e3 * band:g} mm band (s)",
              "saturations", "status"]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r, m in enumerate(metrics):
        learning = "never" if m["learning_time"] is None else f"{m['learning_time']:.2f}"
        status = m["status"] if m["status"] == FINISHED else f"{m['status']}: {m['message']}"
        cells = ([labels[1][r]] if labels else []) + [m["scenario"], m["controller"], f"{1e3 * m['rms_ee_error']:.3f}",
                 f"{1e3 * m['max_ee_error']:.3f}", ", ".join(f"{e:.2e}" for e in m["rms_joint_error"]),
                 learning, ", ".join(str(s) for s in m["saturations"]), status]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def write_summary(metrics: list[dict], out) -> str:
    """Write ``summary.csv`` and ``summary.md`` into ``out``; returns the markdown table."""
    out = Path(out)
    rows = summary_rows(metrics)
    fields = list(dict.fromkeys(key for row in rows for key in row))
    with (out / "summary.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
    table = markdown_table(metrics)
    (out / "summary.md").write_text(f"# {PROG} summary\n\n{table}")
    return table


def run_batch(scenarios: list[Scenario], controllers: list[str], out, plant_config: PlantConfig | None = None,
              params_file=None, band: float = DEFAULT_BAND, progress: bool = True, changes=(),
              supervisor: str | None = None) -> list[dict]:
    """Run every scenario under every controller (each supervised by ``supervisor``, a
    registered name, if given), write each run and the per-scenario comparison plot
    into ``out``, and return the runs' metrics."""
    out = Path(out)
    results = []
    with tqdm(total=len(scenarios) * len(controllers), unit="run", file=sys.stderr,
              disable=not progress or len(scenarios) * len(controllers) < 2) as bar:
        for scenario in scenarios:
            logs = {}
            for controller in controllers:
                label = run_label(controller, supervisor)
                bar.set_postfix_str(f"{scenario.name}/{label}")
                start = time.perf_counter()
                log = run_one(scenario, controller, plant_config, params_file, changes=changes,
                              supervisor=supervisor)
                wall = time.perf_counter() - start
                results.append(write_run(log, out / scenario.name / label, scenario.name, label,
                                         band=band, wall_time=wall, supervised=supervisor is not None))
                logs[label] = log
                bar.update()
            plot_comparison(logs, out / scenario.name / "comparison.png",
                            title=f"{scenario.name}: end-effector error", band=band)
    return results


class _Parser(argparse.ArgumentParser):
    """argparse with its error on one line (usage stays available under --help)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def positive_number(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    defaults = PlantConfig()
    p = _Parser(prog=PROG, description="Run scenario x controller combinations in-process (no ROS) and "
                "write per-run CSV, metrics and plots plus a summary table.")
    p.add_argument("--scenario", nargs="+", required=True, metavar="NAME",
                   help=f"bundled scenario names, paths to scenario .yaml files, or '{ALL}'")
    p.add_argument("--controller", nargs="+", required=True, metavar="NAME",
                   help=f"registered controller types ({', '.join(controller_names())}) or '{ALL}'")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--duration", type=positive_number, metavar="SECONDS",
                   help="run every scenario for this long instead of its own duration")
    p.add_argument("--drop-late-events", action="store_true",
                   help="let --duration end a scenario before some of its events (refused otherwise)")
    p.add_argument("--params-file", type=Path, metavar="FILE",
                   help="ROS 2 parameter file for the controller nodes (default: each controller's bundled file)")
    p.add_argument("--control-period", type=positive_number, default=defaults.control_period, metavar="SECONDS",
                   help="control period T (default %(default)s)")
    p.add_argument("--integration-step", type=positive_number, default=defaults.integration_step, metavar="SECONDS",
                   help="RK4 step of the plant; T must be a whole multiple of it (default %(default)s)")
    p.add_argument("--band", type=positive_number, default=DEFAULT_BAND, metavar="METERS",
                   help="end-effector error band of the learning time (default %(default)s)")
    p.add_argument("--change", action="append", default=[], metavar="K:JOINT:NAME=VALUE",
                   help="reconfigure a controller from sample K on, e.g. 40:joint_1:variant=1 (repeatable); "
                        "the same as a SetParameters request with apply_at_sample = K on the graph")
    p.add_argument("--supervisor", metavar="NAME", default=None,
                   help="switch the MRAC variants during each run with this decision unit (rules); "
                        "off by default; only mrac controllers can be supervised")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    return p


def main(argv=None) -> int:
    """The ``arm_experiment`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or an argument error already reported (2)
        return int(exc.code or 0)
    try:
        if args.supervisor == "off":
            raise ValueError("--supervisor off is the graph's idle mode; arm_experiment runs unsupervised "
                             "without --supervisor")
        plan = check_run(args.scenario, args.controller, control_period=args.control_period,
                         integration_step=args.integration_step, duration=args.duration,
                         drop_late_events=args.drop_late_events,
                         params_file=args.params_file, supervisor=args.supervisor, changes=args.change)
        check_output_folder("--out", args.out)
        args.out.mkdir(parents=True, exist_ok=True)
    except (ValueError, OSError) as exc:  # ScenarioError is a ValueError
        print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for note in plan.notes:
        print(f"{PROG}: note: {note}", file=sys.stderr)
    scenarios, controllers, plant, changes = list(plan.scenarios), list(plan.controllers), plan.plant, plan.changes
    try:
        results = run_batch(scenarios, controllers, args.out, plant, args.params_file, args.band,
                            progress=not args.quiet, changes=changes, supervisor=args.supervisor)
        table = write_summary(results, args.out)
    except ValueError as exc:  # a --change naming a joint or parameter the controller does not have
        print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:   # --out became unwritable or full during the runs
        print(f"{PROG}: error: --out {args.out}: cannot write {exc.filename or 'there'}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
    if not args.quiet:
        print(table, end="")
    return 0 if all(m["status"] == FINISHED for m in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
