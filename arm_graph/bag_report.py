"""``arm_bag_report``: metrics, plots and tables of recorded runs, from their bags alone.

For each bag, ``OUT/<bag>/`` gets what ``arm_experiment`` writes for a run, by
the same code (:func:`arm_graph.experiment.write_run`) on the run read back
from the bag (:func:`arm_graph.bag_analysis.run_log_from_bag`): ``run.csv``,
``metrics.json`` (same keys, same definitions; ``wall_time`` is the recorded
span of ``/joint_states`` in a bag on wall-clock receive time, null in one on
simulated time) and ``plot.png``; a supervised run also gets the
``variant_<joint>`` columns, ``decisions.csv`` and a row of the variant in
force per joint in the plot. Several bags also give ``OUT/comparison.png``
(end-effector error of each) and ``OUT/summary.md`` / ``OUT/summary.csv``.

``--csv`` also exports every topic as ``OUT/<bag>/topics/<topic>.csv`` and
``<topic>.parquet`` (:mod:`arm_graph.topic_export`): one row per message, ``t``
(simulated time, s) and ``log_time_ns`` first, one column per field, joint
arrays by joint (``joint_2.effort``), units in the Parquet schema, so pandas,
PlotJuggler or a spreadsheet reads a run without ROS. ``--html`` also writes ``OUT/<bag>/report.html`` (:mod:`arm_graph.html_report`): one
self-contained page with the metrics, interactive time plots and a 3-D
animation of the arm. ``--foxglove DIR`` writes a copy of one bag with ``/transforms`` and
``/transforms_static`` added (:mod:`arm_graph.foxglove`).

A bag being recorded is refused (``--wait``: waited for), and so is an ``--out``
or ``--foxglove`` folder that is, or lies inside, an input bag's folder (the
report would write into the recording it reads).

Exit status: 0 when every bag was reported; 1 when every bag was reported but
some metric of a report is not a number (NaN: the bag lacks what it is computed
from, e.g. no ``/reference``; a warning names them); 2 for a bag that cannot be
read (one line each) or refused options.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from .bag import BagError, check_not_live, read_bag, read_metadata
from .bag_analysis import run_identity, run_log_from_bag

PROG = "arm_bag_report"


def _custom_data(path) -> dict:
    path = Path(path)
    return (read_metadata(path).get("custom_data") or {}) if path.is_dir() else {}


def _recorded_span(bag: dict, custom_data: dict) -> float | None:
    """The wall-clock span of ``/joint_states``; None for a bag logged on simulated time (it has none)."""
    from arm_interfaces import topics

    from .sim_time import SIM_TIME, TIME_BASIS_KEY

    if custom_data.get(TIME_BASIS_KEY) == SIM_TIME:
        return None
    times = [t for t, _ in bag.get(topics.JOINT_STATES, [])]
    return (max(times) - min(times)) / 1e9 if times else None


def run_title(scenario: str, controller: str, supervisor: str | None, mode: str | None = None) -> str:
    """A run's plot title; it names the supervisor when there is one (the variants are its)."""
    return (f"{scenario} - {controller}" + (f", variants by the {supervisor} supervisor" if supervisor else "")
            + (f" ({mode}, from the bag)" if mode else ""))


def completeness_warnings(bag: dict, log) -> list[str]:
    """What the bag lacks of the run it records: samples without a joint's command, controllers
    whose status topic the recorder did not get (it matched their publishers late or never), and
    messages left out because their bytes do not decode (:class:`arm_graph.bag.BagMessages`)."""
    import numpy as np

    from arm_interfaces import topics

    controlled = int(np.all(np.isfinite(log.position), axis=1).sum()) - 1
    out = []
    for i, joint in enumerate(log.joint_names):
        missing = int(np.isnan(log.command[:controlled, i]).sum())
        if missing:
            out.append(f"{joint}: no recorded command for {missing} of {controlled} samples")
    from .bag_analysis import controller_layouts, controller_values, old_status_nodes

    layouts = controller_layouts(bag)
    for node, layout in sorted(layouts.items()):
        got = len(controller_values(bag, node, layout))
        if got < controlled:
            out.append(f"{topics.controller_values_topic(node)}: {got} of {controlled} samples recorded")
    for topic in sorted(t for t in bag if t.endswith("/status/values") and t.count("/") == 3):
        if topic[1:-len("/status/values")] not in layouts:
            out.append(f"{topic}: no layout that reads on {topic.removesuffix('/values')}/layout: its numbers "
                       "cannot be read")
    # A bag recorded before 2026-12-21: a /<node>/status text per sample.
    for topic in (topics.controller_status_topic(n) for n in old_status_nodes(bag)):
        got = len({m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in bag[topic]})
        if got < controlled:
            out.append(f"{topic}: {got} of {controlled} samples recorded")
    if log.decisions and len({d[0] for d in log.decisions}) < controlled:
        out.append(f"{topics.SUPERVISOR_SETTLED}: decisions of {len({d[0] for d in log.decisions})} "
                   f"of {controlled} samples recorded")
    undecodable = getattr(bag, "undecodable_line", lambda: None)()
    if undecodable:
        out.append(undecodable)
    return out


def report_bag(path, out: Path, csv_topics: bool = False, html: bool = False) -> tuple[dict, object]:
    """Write one bag's report into ``out``; (metrics, RunLog)."""
    from .experiment import DEFAULT_BAND, run_label, write_run

    bag = read_bag(path)
    custom = _custom_data(path)
    ident = run_identity(bag, custom)
    log = run_log_from_bag(path, ident["control_period"] or 0.01, bag=bag)
    scenario = ident["scenario"] or Path(path).name
    controller = ident["controller"] or "unknown"
    supervised = bool(log.decisions)
    label = run_label(controller, ident["supervisor"] if supervised else None)
    metrics = write_run(log, out, scenario, label, band=DEFAULT_BAND, wall_time=_recorded_span(bag, custom),
                        supervised=supervised,
                        title=run_title(scenario, controller, ident["supervisor"] if supervised else None,
                                        ident["mode"]))
    if csv_topics:
        from .topic_export import export_topics

        export_topics(bag, out / "topics")
    if html:
        from arm_interfaces import topics
        from stanford_arm_sim.urdf import stanford_arm_urdf

        from .html_report import write_html

        described = bag.get(topics.ROBOT_DESCRIPTION)
        urdf = described[0][1].data if described else stanford_arm_urdf(len(log.joint_names))
        write_html(log, metrics, urdf, out / "report.html",
                   run_title(scenario, controller, ident["supervisor"] if supervised else None, ident["mode"]))
    for warning in completeness_warnings(bag, log):
        print(f"{PROG}: warning: {path}: {warning}; the columns and plots from it are incomplete",
              file=sys.stderr)
    return metrics, log


def _folder_names(bags: list[str]) -> list[str]:
    """A distinct output folder name per bag (its folder name, numbered on a clash)."""
    names, seen = [], {}
    for b in bags:
        name = Path(b).resolve().name.removesuffix(".mcap") or "bag"
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return names


def write_comparison(results: list[tuple[str, dict, object]], out: Path) -> str:
    """``comparison.png``, ``summary.csv`` and ``summary.md`` of several reported bags; the table."""
    from .experiment import DEFAULT_BAND, markdown_table, summary_rows
    from .plotting import plot_comparison

    names = [n for n, _, _ in results]
    metrics = [m for _, m, _ in results]
    scenarios = sorted({m["scenario"] for m in metrics})
    plot_comparison({n: log for n, _, log in results}, out / "comparison.png",
                    title=f"{', '.join(scenarios)}: end-effector error", band=DEFAULT_BAND)
    rows = [{"bag": n, **row} for n, row in zip(names, summary_rows(metrics))]
    fields = list(dict.fromkeys(key for row in rows for key in row))
    with (out / "summary.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
    table = markdown_table(metrics, labels=("bag", names))
    (out / "summary.md").write_text(f"# {PROG} summary\n\n{table}")
    return table


def nan_metrics(metrics: dict) -> list[str]:
    """The names of the metrics that are not numbers (NaN), per-joint lists included."""
    import math

    def bad(v) -> bool:
        if isinstance(v, (list, tuple)):
            return any(bad(x) for x in v)
        return isinstance(v, float) and math.isnan(v)

    return [name for name, v in metrics.items() if bad(v)]


def _bag_folder(path: str) -> Path:
    p = Path(path).resolve()
    return p.parent if p.is_file() else p


def check_outputs(bags: list[str], out: str, foxglove: str | None) -> None:
    """ValueError unless ``out`` (and ``foxglove``) lie outside every input bag's folder, and
    can be written (a read-only file system is refused before any bag is read)."""
    from .run_checks import check_output_folder

    for option, target in (("--out", out), ("--foxglove", foxglove)):
        if target is None:
            continue
        if option == "--out" or not Path(target).exists():   # an existing --foxglove folder: see write_foxglove_bag
            check_output_folder(option, target)
        t = Path(target).resolve()
        for b in bags:
            folder = _bag_folder(b)
            if t == folder or folder in t.parents:
                raise ValueError(f"{option} {target} is {'the folder of' if t == folder else 'inside'} the input "
                                 f"bag {b}; a report never writes into a bag: choose a folder outside it")


REPORT_EXAMPLES = """examples:
  arm_bag_report bags/demo --out out/demo_report --html        # + report.html: open it in a browser
  arm_bag_report bags/demo bags/load --out out/compare --csv   # + comparison, summary, topics/*.csv|parquet
  arm_bag_report bags/demo --out out/demo_report --foxglove bags/demo_foxglove   # open that in Foxglove
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="Metrics, plots and tables of recorded runs from their bags "
                                 "(what arm_experiment writes for a run), a comparison of several, CSV exports.",
                                 epilog=REPORT_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bags", nargs="+", metavar="BAG", help="bag folders (or .mcap files)")
    ap.add_argument("--out", required=True, help="folder for the report (created; existing files are replaced)")
    ap.add_argument("--csv", action="store_true",
                    help="also export every topic as CSV and Parquet (OUT/<bag>/topics/): t in seconds of "
                         "simulated time, columns by joint (joint_2.effort), units in the Parquet schema")
    ap.add_argument("--html", action="store_true",
                    help="also write OUT/<bag>/report.html: one self-contained page (metrics, interactive time "
                         "plots, a 3-D animation of the arm), nothing fetched when it is viewed")
    ap.add_argument("--foxglove", default=None, metavar="DIR",
                    help="write a copy of the (one) bag with its transforms (/transforms, /transforms_static) "
                         "into the new bag folder DIR")
    ap.add_argument("--wait", action="store_true",
                    help="if a bag is being recorded, wait until the recording ends, then report it")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if args.foxglove and len(args.bags) != 1:
        print(f"{PROG}: error: --foxglove takes exactly one bag", file=sys.stderr)
        return 2
    try:
        check_outputs(args.bags, args.out, args.foxglove)
    except ValueError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    results, failed, not_numbers = [], False, False
    for name, path in zip(_folder_names(args.bags), args.bags):
        try:
            if args.wait:
                check_not_live(_bag_folder(path), wait=True)
            metrics, log = report_bag(path, out / name, args.csv, args.html)
        except (BagError, ValueError, KeyError, IndexError, TypeError, AttributeError, OSError) as e:
            print(f"{PROG}: error: {path}: {e}", file=sys.stderr)
            failed = True
            continue
        results.append((name, metrics, log))
        print(f"{name}: {metrics['scenario']} / {metrics['controller']}, {metrics['steps']} steps, "
              f"{metrics['status']}; RMS ee error {1e3 * metrics['rms_ee_error']:.3f} mm -> {out / name}")
        nan = nan_metrics(metrics)
        if nan:
            not_numbers = True
            print(f"{PROG}: warning: {path}: {', '.join(nan)} {'is' if len(nan) == 1 else 'are'} not a number "
                  f"(NaN): the bag lacks what {'it is' if len(nan) == 1 else 'they are'} computed from",
                  file=sys.stderr)
    if len(results) > 1:
        print(write_comparison(results, out), end="")
    if args.foxglove and results:
        from .foxglove import write_foxglove_bag

        try:
            info = write_foxglove_bag(args.bags[0], args.foxglove)
        except (BagError, ValueError, OSError) as e:
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return 2
        print(f"foxglove: {info.folder} ({info.message_count} messages, /transforms and /transforms_static added)")
    return 2 if failed else (1 if not_numbers else 0)


if __name__ == "__main__":
    sys.exit(main())
