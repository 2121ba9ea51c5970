"""``arm_sweep SPEC --out DIR``: parameter sweeps and Monte Carlo studies on Dask.

Each run of a spec (:mod:`.sweep_spec`) is the in-process engine's closed loop
(:func:`execute`: the controllers built as :func:`.experiment.run_one` builds
them, :func:`arm_runtime.engine.run_closed_loop`, then
:func:`.experiment.run_metrics`), so its result depends on its configuration
alone. Three ways to run them (:func:`run_many`):

* ``--workers N``: a Dask ``LocalCluster`` of N single-threaded worker
  processes on the loopback interface (default: one per core), no dashboard
  unless ``--dashboard`` asks for it (its link is printed);
* ``--scheduler ADDRESS``: an existing Dask cluster (``tcp://host:8786``); the
  workers need this package installed;
* ``--serial``: no Dask, one run after the other in this process.

``OUT/`` receives:

* ``runs.jsonl``: each finished run's result, one line keyed by the hash of
  its configuration (:meth:`.sweep_spec.RunSpec.key`), appended as soon as it
  arrives (:class:`ResultStore`); a restart skips every run found there
  (Ctrl-C, a killed worker or machine: rerun the same command);
* ``runs/<key>.csv``: the run's :mod:`.run_io` CSV, with ``--save-runs``;
* ``results.csv`` (and ``results.parquet`` when pyarrow is installed): one row
  per run in spec order: ``run, key, scenario, controller``, every axis value
  (plus ``repeat``, ``seed``), ``status, error``, then every metric of
  ``metrics.json`` (per-joint lists in ``<metric>_<joint>`` columns; no wall
  time, so the table is the same bit for bit on any worker count);
* ``plots/``: the metric (``--metric``, default ``rms_ee_error``) against each
  numeric axis, a heatmap over the first two, box plots over repeats;
* ``report.html`` with ``--html``: those plots, interactive, and the table, in
  one self-contained page (:func:`.html_report.write_sweep_html`).

A run that raises is a row with status ``error`` and its message (stored: it
fails the same way again). A run whose worker died is ``lost`` and not stored,
so a restart runs it; Dask itself reschedules the in-flight runs of a dead
worker first. Exit status: 0 if every run finished, 1 if any did not, 2 for a
spec that cannot run (one line naming the key, before any run), 130 after
Ctrl-C.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.dh import joint_names

from .experiment import build_supervisor, run_label, run_metrics
from .run_io import write_run_csv
from .sweep_spec import RunSpec, Sweep, load_spec
from arm_interfaces.yaml_io import load_json_text

PROG = "arm_sweep"
ERROR, LOST = "error", "lost"  # a run that raised; a run whose worker died (not stored)
DEFAULT_METRIC = "rms_ee_error"


@dataclass
class RunResult:
    """What one run returns: its key, outcome and metrics (``wall_time`` is kept apart from them)."""

    key: str
    status: str
    error: str = ""
    metrics: dict | None = None
    wall_time: float | None = None
    run_csv: str | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        return {"key": self.key, "status": self.status, "error": self.error, "metrics": self.metrics,
                "wall_time": self.wall_time}


def execute(run: RunSpec, save_run: bool = False) -> RunResult:
    """One run: the engine's closed loop on the run's configuration; never raises for the run's own errors."""
    start = time.perf_counter()
    key = run.key()
    try:
        scenario = run.load_scenario()
        plant = run.plant_config()
        names = joint_names(scenario.joints)
        controllers = build_controllers(run.controller, names, plant.control_period, run.params_file,
                                        dict(run.params))
        supervisor = build_supervisor(run.supervisor, names, plant.control_period)
        log = run_closed_loop(scenario, controllers, plant, supervisor=supervisor)
        metrics = run_metrics(log, scenario.name, run_label(run.controller, run.supervisor), run.band)
        metrics.pop("wall_time", None)
        text = None
        if save_run:  # returned as text: a worker on another machine may not see OUT
            with tempfile.TemporaryDirectory(prefix="arm_sweep_") as tmp:
                text = write_run_csv(log, Path(tmp) / "run.csv").read_text()
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, not the end of the sweep
        return RunResult(key, ERROR, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                         wall_time=time.perf_counter() - start)
    status = metrics["status"]
    return RunResult(key, status, "" if status == "finished" else metrics.get("message", ""), metrics,
                     time.perf_counter() - start, text)


# -- execution --------------------------------------------------------------------------
# Runs a Dask task holds, by default (:func:`default_runs_per_task`): each worker thread gets about
# TASKS_PER_THREAD tasks, so one slow task or a late worker still leaves the others work to take
# (Dask steals queued tasks, never a running one), and no task holds more than MAX_RUNS_PER_TASK
# runs, the work a dying worker or a Ctrl-C loses with it and the step of the progress bar.
TASKS_PER_THREAD = 4
MAX_RUNS_PER_TASK = 16


def default_runs_per_task(runs: int, threads: int) -> int:
    """How many of ``runs`` runs one Dask task holds when ``threads`` worker threads share them.

    A Dask task costs this 2-core machine a few milliseconds of CPU in the client, the scheduler
    and the worker, a good share of a 1.2 s run of ``unknown_load`` under mrac2 (about 20 ms;
    ``python -m arm_graph.sweep_bench`` gives the CPU per run with one run a task and with this
    default), so a task holds as many runs as :data:`TASKS_PER_THREAD` tasks per thread leave, 1 to
    :data:`MAX_RUNS_PER_TASK`. The grouping changes how the runs travel, never a result: each run
    is still :func:`execute` of its configuration alone.
    """
    if runs < 0 or threads < 1:
        raise ValueError(f"default_runs_per_task needs runs >= 0 and threads >= 1, got {runs} and {threads}")
    return max(1, min(MAX_RUNS_PER_TASK, runs // (threads * TASKS_PER_THREAD)))


def execute_all(runs, save_run: bool = False) -> list[RunResult]:
    """:func:`execute` of each of ``runs``, in order: one Dask task's work."""
    return [execute(run, save_run) for run in runs]


def run_many(runs, *, workers: int | None = None, scheduler: str | None = None, serial: bool = False,
             save_runs: bool = False, imports=(), on_result=None, client=None,
             dashboard: str | None = None, runs_per_task: int | None = None) -> list[RunResult]:
    """Run ``runs`` (RunSpecs) and return their results in the same order.

    ``serial``: in this process; else on ``scheduler`` (an address) or on a new
    LocalCluster of ``workers`` (default: one per core), torn down at the end
    (:mod:`.sweep_dask`). Identical configurations run once. ``on_result(i,
    result)`` is called as each run ``i`` (its first index) finishes, in
    completion order; ``imports``: modules every worker imports first; ``client``: an
    open Dask Client to run on instead (left open); ``dashboard``: the new LocalCluster's
    dashboard address (``127.0.0.1:8787``; None: no dashboard). A scheduler without
    workers is warned about on stderr (the runs wait for one). On Dask, each task holds
    ``runs_per_task`` runs (None: :func:`default_runs_per_task` of the runs and the worker threads);
    the results are the same for any grouping, and arrive a task at a time.

    From Python, on a cluster of your own::

        from distributed import Client
        from arm_graph.sweep import run_many
        from arm_graph.sweep_spec import load_spec

        with Client("tcp://10.0.0.1:8786") as client:
            results = run_many(load_spec("docs/sweeps/forgetting_noise.yaml").runs, client=client)
        rows = [r.metrics for r in results]   # RunResult: key, status, error, metrics, ...
    """
    if runs_per_task is not None and (isinstance(runs_per_task, bool) or not isinstance(runs_per_task, int)
                                      or runs_per_task < 1):
        raise ValueError(f"runs_per_task must be a whole number >= 1 (or None), got {runs_per_task!r}")
    keys = [r.key() for r in runs]
    first = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    results: dict[str, RunResult] = {}
    todo = [(k, runs[i]) for k, i in first.items()]

    def arrived(k, result):
        results[k] = result
        if on_result is not None:
            on_result(first[k], result)

    if serial:
        for k, run in todo:
            arrived(k, execute(run, save_runs))
    elif todo:
        from .sweep_dask import run_on_dask

        run_on_dask(todo, execute_all, save_runs, arrived, workers=workers or os.cpu_count() or 1,
                    scheduler=scheduler, imports=imports, lost=lambda k, text: RunResult(k, LOST, text),
                    client=client, dashboard=dashboard,
                    group=default_runs_per_task if runs_per_task is None else (lambda runs, threads: runs_per_task))
    return [results[k] for k in keys]


# -- the results directory ---------------------------------------------------------------
STORE = "runs.jsonl"
# Everything arm_sweep writes into --out (and the .part files it renames into place).
OWN_FILES = (STORE, "results.csv", "results.parquet")
OWN_FOLDERS = {"runs": ".csv", "plots": ".png"}
# LocalCluster worker processes per core, at most: past that they only queue for the cores.
WORKERS_PER_CORE = 4


def check_out(out: Path) -> None:
    """ValueError unless ``out`` is a new folder or one that holds this kind of sweep's results
    only (resume): its ``runs.jsonl`` and nothing arm_sweep would not have written. A user's own
    ``results.csv`` or ``plots/*.png`` are never overwritten, through a symbolic link neither."""
    if not (out.exists() or out.is_symlink()):
        parent = next((p for p in out.absolute().parents if p.exists()), Path("/"))
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"--out {out}: cannot create it ({parent} is not writable)")
        return
    if not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    entries = sorted(out.iterdir())
    if entries:
        foreign = []
        for entry in entries:
            name = entry.name.removesuffix(".part")
            if entry.is_symlink():
                foreign.append(entry.name)
            elif entry.is_dir() and name in OWN_FOLDERS:
                foreign += [f"{entry.name}/{p.name}" for p in entry.iterdir()
                            if p.is_symlink() or not p.is_file() or not p.name.removesuffix(".part").endswith(
                                OWN_FOLDERS[name])]
            elif not (entry.is_file() and name in OWN_FILES):
                foreign.append(entry.name)
        store = out / STORE
        if not store.is_file() or store.is_symlink():
            raise ValueError(f"--out {out}: holds files that no sweep wrote there (no {STORE}: "
                             f"{', '.join(e.name for e in entries[:3])}{', ...' if len(entries) > 3 else ''}); "
                             "sweep into a new folder")
        if foreign:
            raise ValueError(f"--out {out}: holds files arm_sweep does not write ({', '.join(foreign[:3])}"
                             f"{', ...' if len(foreign) > 3 else ''}); sweep into a new folder, or move them")
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"--out {out}: not writable")


def check_scheduler(address: str) -> None:
    """ValueError unless ``address`` is a Dask address (scheme, host and port); reaching it is
    tried later."""
    from distributed.comm.addressing import get_address_host_port

    try:
        get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"--scheduler {address}: not a Dask scheduler address like tcp://HOST:8786 "
                         f"({' '.join(str(exc).split())})") from None


class ResultStore:
    """``OUT/runs.jsonl``: one JSON line per finished run, appended (and flushed) as it arrives.

    Appending a line costs a fraction of a millisecond where a file per run costs
    several; a line cut short by a kill is ignored when read, so that run counts
    as missing. The last line of a key wins. Run CSVs (``--save-runs``) are
    files of their own, ``OUT/runs/<key>.csv``, written before their line.
    """

    def __init__(self, out: Path):
        self.out = Path(out)
        self.path = self.out / STORE

    def load(self) -> dict[str, RunResult]:
        found = {}
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return found
        for line in text.splitlines():
            try:
                data = load_json_text(line, str(self.path))
                result = RunResult(data["key"], data["status"], data.get("error", ""), data.get("metrics"),
                                   data.get("wall_time"))
            except (ValueError, KeyError, TypeError):
                continue  # a torn line: that run is missing
            found[result.key] = result
        return found

    def __enter__(self):
        self.out.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a")
        if self._file.tell() and not self.path.read_bytes().endswith(b"\n"):
            self._file.write("\n")  # after a torn last line: start a fresh one
        return self

    def add(self, result: RunResult) -> None:
        if result.run_csv is not None:
            folder = self.out / "runs"
            folder.mkdir(exist_ok=True)
            _atomic_write(folder / f"{result.key}.csv", result.run_csv)
        self._file.write(json.dumps(result.to_json(), separators=(",", ":"), allow_nan=True) + "\n")
        self._file.flush()

    def __exit__(self, *exc):
        self._file.close()


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    os.replace(tmp, path)


def _text(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if v != v else float.__repr__(v)
    return str(v)


META = ("run", "key", "scenario", "controller")
SKIPPED_METRICS = ("scenario", "controller", "status", "message", "joint_names", "wall_time")


def metric_columns(band: float, joints: int = 3) -> list[str]:
    """The numeric columns of ``results.csv`` that ``--metric`` can name: the metrics of a run
    (per joint: ``<metric>_<joint>``), as :func:`table_rows` lays them out, read off the metrics
    of a two-sample run made of zeros (the same code as every run's)."""
    import numpy as np

    from arm_runtime.engine import RunLog

    names = joint_names(joints)
    z = np.zeros((2, joints))
    log = RunLog(joint_names=tuple(names), period=0.01, t=np.arange(2) * 0.01, position=z, velocity=z,
                 effort=z, command=z, ref_position=z, ref_velocity=z, ref_acceleration=z,
                 power=np.ones(2, dtype=bool), load=np.zeros(2, dtype=bool), status="finished",
                 saturations=np.zeros(joints, dtype=int), limit_hits=np.zeros(joints, dtype=int))
    columns = []
    for name, value in run_metrics(log, "s", "c", band).items():
        if name in SKIPPED_METRICS:
            continue
        if isinstance(value, list) and len(value) == joints:
            columns += [f"{name}_{j}" for j in names]
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            columns.append(name)
    return columns


def table_rows(sweep: Sweep, results: list[RunResult | None]) -> list[dict]:
    """One row per run of ``sweep`` (None: not run yet, status ``pending``)."""
    rows = []
    for i, (run, res) in enumerate(zip(sweep.runs, results)):
        row = {"run": i, "key": run.key(), "scenario": run.scenario, "controller": run.controller}
        row.update((k, v) for k, v in run.labels if k not in META)
        row["status"] = "pending" if res is None else res.status
        row["error"] = "" if res is None else res.error
        m = (res.metrics if res is not None else None) or {}
        if m:
            row["scenario"], row["controller"] = m["scenario"], m["controller"]
        names = m.get("joint_names", [])
        for name, value in m.items():
            if name in SKIPPED_METRICS:
                continue
            if isinstance(value, list) and len(value) == len(names):
                row.update((f"{name}_{j}", v) for j, v in zip(names, value))
            else:
                row[name] = value
        rows.append(row)
    return rows


def provenance(sweep: Sweep) -> dict[str, str]:
    """What ``results.parquet`` stores about where its rows come from (schema metadata): the spec's
    text (``spec``), its ``base`` settings as JSON, and the commit of this package's checkout
    (``commit``; '' outside a git checkout, ``-dirty`` appended when it has uncommitted changes)."""
    import subprocess

    import yaml

    path = Path(sweep.source)
    text = path.read_text() if path.is_file() else ""
    try:
        data = yaml.safe_load(text) if text else {}
    except yaml.YAMLError:
        data = {}
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        commit = head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "") if head.returncode == 0 else ""
    except (OSError, subprocess.TimeoutExpired):
        commit = ""
    base = data.get("base") if isinstance(data, dict) else None
    return {"spec": text, "spec_path": path.name, "base": json.dumps(base or {}, sort_keys=True),
            "commit": commit}


def write_table(rows: list[dict], out: Path, metadata: dict[str, str] | None = None) -> list[Path]:
    """``results.csv`` (floats as the shortest text that parses back to the same double), and
    ``results.parquet`` if pyarrow is installed, ``metadata`` in its schema (:func:`provenance`);
    returns the files written."""
    fields = list(dict.fromkeys(key for row in rows for key in row))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(fields)
    for row in rows:
        writer.writerow([_text(row.get(f)) for f in fields])
    _atomic_write(out / "results.csv", buffer.getvalue())
    written = [out / "results.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    columns = {}
    for f in fields:
        values = [row.get(f) for row in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {int, float} and kinds:
            values = [None if v is None else float(v) for v in values] if float in kinds else values
        elif kinds:
            values = [None if v is None else _text(v) for v in values]
        columns[f] = values
    tmp = out / "results.parquet.part"
    table = pa.table(columns)
    if metadata:
        table = table.replace_schema_metadata(metadata)
    pq.write_table(table, tmp)
    os.replace(tmp, out / "results.parquet")
    return written + [out / "results.parquet"]


# -- the command ---------------------------------------------------------------------------
def sweep_results(sweep: Sweep, out: Path, *, workers=None, scheduler=None, serial=False, save_runs=False,
                  progress=False, dashboard=None, runs_per_task=None) -> tuple[list[RunResult | None], int]:
    """Run the runs of ``sweep`` not yet stored in ``out`` and store them; returns every run's
    result (in spec order) and how many ran now (``runs_per_task``: as :func:`run_many`'s)."""
    keys = [r.key() for r in sweep.runs]
    store = ResultStore(out)
    found = store.load()
    done = {k: found[k] for k in dict.fromkeys(keys)
            if k in found and (not save_runs or found[k].metrics is None or (out / "runs" / f"{k}.csv").exists())}
    missing = [r for r, k in zip(sweep.runs, keys) if k not in done]
    unique_missing = len(dict.fromkeys(r.key() for r in missing))
    bar = tqdm(total=unique_missing, unit="run", file=sys.stderr, disable=not progress or not unique_missing)

    with store:
        def arrived(_, result):
            if result.status != LOST:
                store.add(result)
            done[result.key] = result
            bar.update()

        try:
            run_many(missing, workers=workers, scheduler=scheduler, serial=serial, save_runs=save_runs,
                     imports=sweep.imports, on_result=arrived, dashboard=dashboard, runs_per_task=runs_per_task)
        finally:
            bar.close()
    return [done.get(k) for k in keys], unique_missing


def finish(sweep: Sweep, out: Path, results, metric: str = DEFAULT_METRIC, html: bool = False) -> list[dict]:
    rows = table_rows(sweep, results)
    write_table(rows, out, provenance(sweep))
    from .sweep_plots import plot_sweep

    plot_sweep(sweep, rows, out / "plots", metric)
    if html:
        from .html_report import write_sweep_html

        write_sweep_html(sweep, rows, metric, out / "report.html")
    return rows


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


SWEEP_EXAMPLES = """examples:
  arm_sweep docs/sweeps/forgetting_noise.yaml --out out/sweep                 # a LocalCluster, one worker per core
  arm_sweep docs/sweeps/forgetting_noise.yaml --out out/sweep --dry-run       # list the runs, run nothing
  arm_sweep docs/sweeps/forgetting_noise.yaml --out out/sweep --scheduler tcp://10.0.0.1:8786
"""


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Run the runs of a sweep spec (YAML) with the in-process engine, serially "
                "or on Dask, and write one table with a row per run, plus plots. Resumable: finished runs "
                "are skipped when the same command is run again.", epilog=SWEEP_EXAMPLES,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", type=Path, metavar="SPEC", help="sweep spec (YAML, see docs/sweeps/)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder (created if missing)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="LocalCluster worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.1:8786")
    where.add_argument("--serial", action="store_true", help="no Dask: every run in this process, in order")
    p.add_argument("--dashboard", nargs="?", const="127.0.0.1:8787", default=None, metavar="ADDRESS",
                   help="serve the LocalCluster's Dask dashboard (default address 127.0.0.1:8787) and print "
                        "its link; with --scheduler, print that scheduler's link (off by default)")
    p.add_argument("--runs-per-task", type=int, metavar="N",
                   help=f"runs each Dask task holds (default: enough for about {TASKS_PER_THREAD} tasks per "
                        f"worker thread, 1 to {MAX_RUNS_PER_TASK}); a task's results arrive, and are stored, "
                        "together")
    p.add_argument("--save-runs", action="store_true", help="keep each run's run.csv (OUT/runs/<key>.csv)")
    p.add_argument("--metric", default=DEFAULT_METRIC, metavar="NAME", help="metric of the plots (default %(default)s)")
    p.add_argument("--html", action="store_true",
                   help="also write OUT/report.html: the plots (interactive) and the table in one "
                        "self-contained page")
    p.add_argument("--dry-run", action="store_true", help="check the spec and list the runs; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    return p


def main(argv=None) -> int:
    """The ``arm_sweep`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    for flag, value in (("--dashboard", args.dashboard), ("--runs-per-task", args.runs_per_task)):
        if value is not None and args.serial:
            print(f"{PROG}: error: {flag} needs Dask (not --serial)", file=sys.stderr)
            return 2
    most = WORKERS_PER_CORE * (os.cpu_count() or 1)
    try:
        if args.workers is not None and not 1 <= args.workers <= most:
            raise ValueError(f"--workers must be 1 to {most} ({WORKERS_PER_CORE} per core), got {args.workers}")
        if args.runs_per_task is not None and args.runs_per_task < 1:
            raise ValueError(f"--runs-per-task must be at least 1, got {args.runs_per_task}")
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        sweep = load_spec(args.spec)
        if not args.dry_run:
            check_out(args.out)
    except ValueError as exc:   # SpecError is one
        print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    known = metric_columns(sweep.runs[0].band) if sweep.runs else []
    if sweep.runs and args.metric not in known:
        print(f"{PROG}: error: --metric {args.metric}: not a metric of the runs; known: {', '.join(known)}",
              file=sys.stderr)
        return 2
    if args.dry_run:
        for i, run in enumerate(sweep.runs):
            print(i, run.key(), " ".join(f"{k}={v}" for k, v in run.labels) or run.scenario)
        return 0
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"{PROG}: error: --out {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    progress = not args.quiet and sys.stderr.isatty()
    try:
        results, ran = sweep_results(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                                     serial=args.serial, save_runs=args.save_runs, progress=progress,
                                     dashboard=args.dashboard, runs_per_task=args.runs_per_task)
    except ConnectionError as exc:  # --scheduler: nobody there
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:   # a read-only or full file system under --out
        print(f"{PROG}: error: --out {args.out}: cannot write {exc.filename or 'there'}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        keys = [r.key() for r in sweep.runs]
        found = ResultStore(args.out).load()
        results = [found.get(k) for k in keys]
        finish(sweep, args.out, results, args.metric, args.html)
        have = sum(r is not None for r in results)
        print(f"{PROG}: interrupted: {have} of {len(keys)} runs stored in {args.out}; run the same command "
              "again to finish", file=sys.stderr)
        return 130
    rows = finish(sweep, args.out, results, args.metric, args.html)
    wall = time.perf_counter() - start
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    if not args.quiet:
        print(f"{PROG}: {len(rows)} runs ({ran} run now, {len(rows) - ran} from {args.out / STORE}); "
              + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + f"; {wall:.1f} s; table "
              f"{args.out / 'results.csv'}", file=sys.stderr)
    return 0 if all(row["status"] == "finished" for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
