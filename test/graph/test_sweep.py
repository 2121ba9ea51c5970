"""arm_sweep: spec refusals, the table, 1 vs 2 workers bit for bit, resume after an interruption,
failed runs and a worker that dies mid-sweep."""
import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from arm_graph.sweep import main
from arm_graph.sweep_spec import SpecError, derived_seed, load_spec, parse_spec

pytestmark = pytest.mark.slow   # starts dask workers and runs sweeps (`make test-fast` leaves it out)

ARM_SWEEP = str(Path(sys.executable).with_name("arm_sweep"))

# 2 forgetting factors x 2 payloads x 2 repeats with sensor noise: 8 short runs.
SMALL = {
    "sweep": 1, "name": "small",
    "base": {"scenario": "unknown_load", "controller": "mrac2", "duration": 0.7,
             "plant": {"sensor_noise": 1.0e-4}},
    "axes": {"mrac.forgetting": [0.9, 0.99], "plant.payload_mass": [2.0, 5.4]},
    "repeats": 2,
}


def write_spec(path: Path, spec: dict) -> Path:
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def stored(out: Path) -> dict:
    """key -> result line of OUT/runs.jsonl."""
    lines = (out / "runs.jsonl").read_text().splitlines() if (out / "runs.jsonl").exists() else []
    return {json.loads(line)["key"]: json.loads(line) for line in lines}


def rows(out: Path) -> list[dict]:
    with (out / "results.csv").open(newline="") as f:
        return list(csv.DictReader(f))


# -- refusals -----------------------------------------------------------------------
def _with(**base):
    """SMALL with these base keys replaced."""
    spec = json.loads(json.dumps(SMALL))
    spec["base"].update(base)
    return spec


REFUSALS = [
    # (what, spec, text the one line must hold)
    ("unknown parameter", {**SMALL, "axes": {"mrac.nope": [1.0]}}, "axes.mrac.nope"),
    ("out of range", {**SMALL, "axes": {"mrac.forgetting": [0.9, 1.5]}}, "axes.mrac.forgetting"),
    ("out of range in base", _with(params={"mrac.forgetting": -1.0}), "base.params.mrac.forgetting"),
    ("unknown scenario", _with(scenario="no_such_motion"), "base.scenario"),
    ("unknown scenario on an axis", {**SMALL, "axes": {"scenario": ["step", "no_such_motion"]}}, "axes.scenario"),
    ("unknown controller", _with(controller="no_such_law"), "base.controller"),
    ("unknown controller type in a key", {**SMALL, "axes": {"nolaw.kp": [1.0]}}, "axes.nolaw.kp"),
    ("empty axis", {**SMALL, "axes": {"mrac.forgetting": []}}, "axes.mrac.forgetting"),
    ("empty grid", {**SMALL, "axes": {"plant.payload_mass": {"grid": {"start": 1, "stop": 2, "num": 0}}}},
     "axes.plant.payload_mass"),
    ("unknown plant setting", {**SMALL, "axes": {"plant.gravity": [9.0]}}, "axes.plant.gravity"),
    ("negative friction", {**SMALL, "axes": {"plant.friction": [1.0, -1.0]}}, "axes.plant.friction"),
    ("payload without a grasp", _with(scenario="step"), "axes.plant.payload_mass"),
    ("parameter of no run's law", {**SMALL, "axes": {"pid.kp": [10.0]}}, "axes.pid.kp"),
    ("unknown top key", {**SMALL, "axis": {}}, "axis"),
    ("seed and repeats", _with(plant={"noise_seed": 3}), "repeats"),
    ("unknown supervisor", _with(supervisor="oracle"), "supervisor"),
    # The grid would hold runs that differ in a payload they never grasp.
    ("a duration that ends the scenario before its grasp", _with(duration=0.5),
     "base.duration: 0.5 s ends unknown_load before grasp at 0.6 s; give a longer duration, or "
     "drop_late_events: true"),
    ("a payload on a grasp the duration drops", {**_with(duration=0.5), "drop_late_events": True},
     "axes.plant.payload_mass: scenario 'unknown_load' grasps no payload in 0.5 s"),
    ("drop_late_events as text", {**SMALL, "drop_late_events": "yes"}, "drop_late_events: true or false"),
]


@pytest.mark.parametrize("what, spec, key", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_a_bad_spec_is_refused_before_any_run(tmp_path, capsys, what, spec, key):
    out = tmp_path / "out"
    code = main([str(write_spec(tmp_path / "spec.yaml", spec)), "--out", str(out), "--serial"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("arm_sweep: error: "), err
    assert key in err, err
    assert "Traceback" not in err
    assert not out.exists()   # nothing ran, nothing was written


def test_drop_late_events_lets_a_duration_end_the_scenario_before_its_events():
    spec = {**_with(duration=0.5), "axes": {"mrac.forgetting": [0.9, 0.99]}, "drop_late_events": True}
    sweep = parse_spec(spec)
    assert [r.load_scenario().duration for r in sweep.runs] == [0.5] * 4
    with pytest.raises(SpecError, match="ends unknown_load before grasp at 0.6 s"):
        parse_spec({**spec, "drop_late_events": False})


def test_a_missing_or_broken_spec_is_one_line(tmp_path, capsys):
    assert main([str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")]) == 2
    (tmp_path / "bad.yaml").write_text("sweep: [1\n")
    assert main([str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "cannot be read" in err[0] and "not valid YAML" in err[1]


def test_the_example_spec_loads():
    root = Path(__file__).resolve().parents[2]
    s = load_spec(root / "docs" / "sweeps" / "forgetting_noise.yaml")
    assert len(s.runs) == 4 * 3 * 3 and s.axes == ("mrac.forgetting", "plant.sensor_noise")


# -- expansion ---------------------------------------------------------------------------
def test_grid_random_and_derived_seeds(tmp_path):
    spec = {"sweep": 1, "base": {"scenario": "unknown_load", "controller": "computed_torque"},
            "axes": {"computed_torque.inertia_error": {"grid": {"start": -0.2, "stop": 0.2, "num": 3}},
                     "plant.payload_side": {"random": {"count": 2, "low": 0.05, "high": 0.2, "seed": 4}},
                     "plant.sensor_noise": [1.0e-3]},
            "repeats": 3}
    a = load_spec(write_spec(tmp_path / "a.yaml", spec))
    b = load_spec(write_spec(tmp_path / "b.yaml", spec))
    assert len(a.runs) == 3 * 2 * 3
    assert [r.key() for r in a.runs] == [r.key() for r in b.runs]          # the same runs every time
    assert len({r.key() for r in a.runs}) == len(a.runs)
    labels = [dict(r.labels) for r in a.runs]
    assert [x["computed_torque.inertia_error"] for x in labels[::6]] == [-0.2, 0.0, 0.2]
    sides = {x["plant.payload_side"] for x in labels}
    assert len(sides) == 2 and all(0.05 <= v <= 0.2 for v in sides)
    first = a.runs[0]
    seed = dict(first.plant)["noise_seed"]
    assert seed == dict(first.labels)["seed"]
    without = {**first.configuration(), "plant": {k: v for k, v in first.plant if k != "noise_seed"}}
    text = json.dumps({"configuration": without, "repeat": 0}, sort_keys=True, separators=(",", ":"))
    assert seed == derived_seed(without, 0) == int(hashlib.sha256(text.encode()).hexdigest()[:8], 16)
    assert len({dict(r.plant)["noise_seed"] for r in a.runs[:3]}) == 3     # one seed per repeat
    pc = first.plant_config()
    assert pc.position_noise == (1e-3,) * 3 and pc.velocity_noise == (2 ** 0.5 * 1e-3 / 0.01,) * 3
    assert first.load_scenario().events_spec[0]["side"] == dict(first.labels)["plant.payload_side"]


def test_a_parameter_reaches_the_laws_of_its_type_only(tmp_path):
    spec = {"sweep": 1, "base": {"scenario": "step", "controller": "pid"},
            "axes": {"controller": ["pid", "mrac1"], "mrac.forgetting": [0.9, 0.95]}}
    s = load_spec(write_spec(tmp_path / "s.yaml", spec))
    params = [(r.controller, dict(r.params)) for r in s.runs]
    assert params == [("pid", {}), ("pid", {}), ("mrac1", {"forgetting": 0.9}), ("mrac1", {"forgetting": 0.95})]
    assert s.runs[0].key() == s.runs[1].key()  # the same configuration: run once


# -- running -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("serial")
    spec = write_spec(root / "small.yaml", SMALL)
    code = main([str(spec), "--out", str(root / "out"), "--serial", "--quiet", "--save-runs", "--html"])
    return code, spec, root / "out"


def test_table_has_a_row_per_run_with_axes_metrics_and_status(serial_sweep):
    code, spec, out = serial_sweep
    assert code == 0
    table = rows(out)
    s = load_spec(spec)
    assert [r["key"] for r in table] == [run.key() for run in s.runs]
    for row, run in zip(table, s.runs):
        labels = dict(run.labels)
        assert float(row["mrac.forgetting"]) == labels["mrac.forgetting"]
        assert float(row["plant.payload_mass"]) == labels["plant.payload_mass"]
        assert int(row["seed"]) == labels["seed"] and int(row["repeat"]) == labels["repeat"]
        assert row["status"] == "finished" and row["error"] == ""
        m = stored(out)[row["key"]]["metrics"]
        assert float(row["rms_ee_error"]) == m["rms_ee_error"]
        assert float(row["max_joint_error_joint_3"]) == m["max_joint_error"][2]
        assert (out / "runs" / f"{row['key']}.csv").stat().st_size > 0
    assert "wall_time" not in table[0]
    # Repeats differ only by their noise draws: other results, same everything else.
    assert table[0]["rms_ee_error"] != table[1]["rms_ee_error"]
    plots = sorted(p.name for p in (out / "plots").iterdir())
    assert "rms_ee_error_heatmap.png" in plots and "rms_ee_error_repeats.png" in plots
    assert "rms_ee_error_vs_mrac.forgetting.png" in plots


def test_parquet_holds_the_csv(serial_sweep):
    import pyarrow.parquet as pq

    _, _, out = serial_sweep
    t = pq.read_table(out / "results.parquet").to_pydict()
    table = rows(out)
    assert t["key"] == [r["key"] for r in table]
    assert t["rms_ee_error"] == [float(r["rms_ee_error"]) for r in table]


def test_parquet_stores_the_spec_its_base_settings_and_the_commit(serial_sweep):
    import pandas as pd
    import pyarrow.parquet as pq

    _, spec, out = serial_sweep
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(out / "results.parquet").metadata.items()}
    assert meta["spec"] == spec.read_text() and yaml.safe_load(meta["spec"]) == SMALL
    assert json.loads(meta["base"]) == SMALL["base"]
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=Path(__file__).parent).stdout.strip()
    assert meta["commit"].removesuffix("-dirty") == head and len(head) == 40
    df = pd.read_parquet(out / "results.parquet")   # what a pandas user does
    assert list(df["key"]) == [r["key"] for r in rows(out)]


def test_the_html_page_renders_offline_with_its_plots_and_every_run(serial_sweep, tmp_path):
    from browser import browse

    _, _, out = serial_sweep
    page = out / "report.html"
    assert "<script src=" not in page.read_text()
    dom = browse(page, "--dump-dom", tmp_path=tmp_path).stdout
    plots = dom[dom.index('id="sweepplots"'):dom.index('id="runs"')]
    # rms_ee_error vs each of the two axes, and a box per forgetting factor over the repeats.
    assert plots.count('class="trace scatter') == 2 and plots.count('class="trace boxes') == 2
    assert dom[dom.index('id="runs"'):].count("<tr>") == 1 + len(rows(out))


def test_a_run_is_the_engine_run(serial_sweep):
    """The row of a run equals arm_experiment's metrics of the same configuration, computed directly."""
    from arm_graph.experiment import run_metrics
    from arm_runtime.engine import build_controllers, run_closed_loop

    _, spec, out = serial_sweep
    run = load_spec(spec).runs[3]
    scenario = run.load_scenario()
    log = run_closed_loop(scenario, build_controllers("mrac2", ("joint_1", "joint_2", "joint_3"), 0.01, None,
                                                      dict(run.params)), run.plant_config())
    direct = run_metrics(log, scenario.name, "mrac2", run.band)
    direct.pop("wall_time")
    assert stored(out)[run.key()]["metrics"] == json.loads(json.dumps(direct))


def test_one_and_two_workers_give_the_serial_table_bit_for_bit(serial_sweep, tmp_path):
    _, spec, serial_out = serial_sweep
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        assert main([str(spec), "--out", str(out), "--workers", workers, "--quiet"]) == 0
        assert (out / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes(), workers


def test_runs_grouped_into_tasks_give_the_serial_table_bit_for_bit(serial_sweep, tmp_path):
    """Tasks of 3 runs (3, 3 and 2 of the 8), and of 1 on one worker, where the default groups 2."""
    _, spec, serial_out = serial_sweep
    for workers, per_task in (("2", "3"), ("1", "1")):
        out = tmp_path / f"w{workers}_{per_task}"
        assert main([str(spec), "--out", str(out), "--workers", workers, "--runs-per-task", per_task,
                     "--quiet"]) == 0
        assert (out / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes(), (workers, per_task)


def test_the_default_task_holds_runs_for_four_tasks_a_thread_up_to_sixteen():
    from arm_graph.sweep import MAX_RUNS_PER_TASK, TASKS_PER_THREAD, default_runs_per_task

    assert (TASKS_PER_THREAD, MAX_RUNS_PER_TASK) == (4, 16)
    cases = {(0, 2): 1, (7, 2): 1, (8, 2): 1, (16, 2): 2, (24, 2): 3, (24, 1): 6, (50, 1): 12, (1000, 2): 16,
             (1000, 64): 3, (5, 64): 1}
    assert {c: default_runs_per_task(*c) for c in cases} == cases
    with pytest.raises(ValueError, match="threads >= 1"):
        default_runs_per_task(8, 0)


def test_a_task_key_names_its_runs():
    from arm_graph.sweep_dask import task_key

    assert task_key(["abc"]) == "arm-sweep-abc"   # a task of one run: the run's key, as before grouping
    a, b = task_key(["k1", "k2"]), task_key(["k1", "k3"])
    assert a != b and a.startswith("arm-sweep-") and a.endswith("-2")   # the same first run, other runs
    assert task_key(["k1", "k2"]) == a and task_key(["k2", "k1"]) != a


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_run_many_refuses_a_task_without_runs(bad):
    from arm_graph.sweep import run_many

    with pytest.raises(ValueError, match="runs_per_task must be a whole number >= 1"):
        run_many(parse_spec(SMALL).runs[:1], runs_per_task=bad)


def test_an_existing_scheduler_gives_the_same_table(serial_sweep, tmp_path):
    from arm_graph.sweep_dask import close_cluster, local_cluster

    _, spec, serial_out = serial_sweep
    cluster = local_cluster(1)
    try:
        assert main([str(spec), "--out", str(tmp_path / "out"), "--scheduler", cluster.scheduler_address,
                     "--quiet"]) == 0
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    finally:
        close_cluster(cluster)
    assert (tmp_path / "out" / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes()


def test_a_scheduler_without_workers_is_warned_about_and_the_runs_wait_for_one(tmp_path):
    import threading

    from arm_graph.sweep_dask import close_cluster, local_cluster

    spec = write_spec(tmp_path / "one.yaml", {**SMALL, "axes": {"mrac.forgetting": [0.9]}, "repeats": 1})
    cluster = local_cluster(0)
    try:
        proc = subprocess.Popen([ARM_SWEEP, str(spec), "--out", str(tmp_path / "out"), "--scheduler",
                                 cluster.scheduler_address, "--quiet"], stderr=subprocess.PIPE, text=True)
        first = []
        reader = threading.Thread(target=lambda: first.append(proc.stderr.readline()), daemon=True)
        reader.start()
        reader.join(120)
        assert first and first[0].startswith("arm_sweep: warning: the Dask scheduler at tcp://127.0.0.1:") \
            and f"no workers; the runs wait until one connects (start one with: dask worker " \
                f"{cluster.scheduler_address})" in first[0], first
        cluster.scale(1)
        _, rest = proc.communicate(timeout=240)
        assert proc.returncode == 0, rest
    finally:
        if proc.poll() is None:
            proc.kill()
        close_cluster(cluster)
    assert len(rows(tmp_path / "out")) == 1


def _closing_heartbeat_filtered() -> bool:
    import logging

    from arm_graph.sweep_dask import ClosingHeartbeat

    return any(isinstance(f, ClosingHeartbeat) for f in logging.getLogger("distributed.worker").filters)


def test_only_the_heartbeat_a_workers_own_close_cuts_short_is_kept_out_of_its_log():
    import logging

    from distributed.comm.core import CommClosedError
    from distributed.core import Status

    from arm_graph.sweep_dask import ClosingHeartbeat

    def record(exc, text="Failed to communicate with scheduler during heartbeat."):
        return logging.LogRecord("distributed.worker", logging.ERROR, "worker.py", 1206, text, (),
                                 (type(exc), exc, None))

    class Worker:
        status = Status.running

    # Both ways Worker.close cuts a heartbeat short: still connecting, and waiting for the answer.
    pool_closing = CommClosedError("ConnectionPool closing.")
    stream_closed = CommClosedError("in <TCP (closed) ConnectionPool.heartbeat_worker local=tcp://127.0.0.1:46178 "
                                    "remote=tcp://127.0.0.1:45735>: Stream is closed")
    timed_out = OSError("Timed out trying to connect to tcp://127.0.0.1:1")
    quiet = ClosingHeartbeat()
    assert quiet.filter(record(pool_closing)) and quiet.filter(record(stream_closed))   # no worker watched
    a, b = Worker(), Worker()
    quiet.watch(a)
    quiet.watch(b)
    # While a worker runs, every failed heartbeat is kept: the scheduler may have gone away under it.
    assert quiet.filter(record(stream_closed)) and quiet.filter(record(pool_closing))
    a.status = Status.closing
    assert quiet.filter(record(stream_closed))          # b, in the same process, still runs
    b.status = Status.closed
    assert not quiet.filter(record(stream_closed)) and not quiet.filter(record(pool_closing))
    assert quiet.filter(record(timed_out))              # no connection its close ended
    assert quiet.filter(record(pool_closing, "Unexpected exception during heartbeat."))
    a.status = b.status = Status.closing_gracefully     # retiring: still running its tasks
    assert quiet.filter(record(stream_closed))
    del a, b                                            # a worker gone is not watched any more
    assert quiet.filter(record(stream_closed))


def _close_under_a_heartbeat(quiet: bool) -> int:
    """A one-worker cluster closed while its worker's heartbeat waits for the scheduler's answer
    (the scheduler, in this process, holds every answer back 3 s): the race of a sweep's close,
    made certain. ``quiet``: the sweeps' cluster (``local_cluster``); else Dask's own, without
    QuietClose. Returns how many heartbeats were on their way."""
    import asyncio
    import logging

    from distributed import LocalCluster

    from arm_graph.sweep_dask import close_cluster, local_cluster

    cluster = local_cluster(1) if quiet else LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                                          host="127.0.0.1", dashboard_address=None,
                                                          silence_logs=logging.ERROR)
    calls = []

    async def held_back(*args, **kwargs):
        calls.append(1)
        await asyncio.sleep(3.0)
        return {"status": "OK", "time": time.time(), "heartbeat-interval": 0.5}

    try:
        cluster.scheduler.handlers["heartbeat_worker"] = held_back
        deadline = time.monotonic() + 30
        while not calls and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        close_cluster(cluster)
    return len(calls)


def test_a_worker_closed_while_its_heartbeat_waits_logs_no_traceback(capfd):
    failed = "Failed to communicate with scheduler during heartbeat"
    # Without the sweep's plugin the closing worker logs the cut heartbeat, with a traceback.
    assert _close_under_a_heartbeat(quiet=False) >= 1
    assert failed in capfd.readouterr().err
    # The sweeps' cluster, with no run on it (as the dashboard test closes one), does not: its workers
    # have the plugin from their start, and the record is judged by the worker's state, closing.
    assert _close_under_a_heartbeat(quiet=True) >= 1
    assert failed not in capfd.readouterr().err


def test_run_many_on_a_client_of_yours_as_the_readme_shows(serial_sweep):
    from distributed import Client

    from arm_graph.sweep import run_many
    from arm_graph.sweep_dask import close_cluster, local_cluster

    _, spec, serial_out = serial_sweep
    cluster = local_cluster(1)
    try:
        with Client(cluster.scheduler_address) as client:
            results = run_many(load_spec(spec).runs, client=client)
            assert client.status == "running"   # left open
            # Its workers' logs now keep out the heartbeat their own close cuts short (sweep_dask.ClosingHeartbeat).
            assert list(client.run(_closing_heartbeat_filtered).values()) == [True]
    finally:
        close_cluster(cluster)
    assert [r.metrics["rms_ee_error"] for r in results] == [float(r["rms_ee_error"]) for r in rows(serial_out)]


def test_the_runners_cluster_slows_its_periodic_checks_on_every_process():
    """QUIET_CLUSTER reaches the scheduler and the workers (the nannies hand it on), and a cluster
    built with NO_PROFILE keeps Dask's own intervals; both leave the profile off."""
    import dask
    from distributed import Client

    from arm_graph.sweep_dask import NO_PROFILE, QUIET_CLUSTER, close_cluster, local_cluster

    keys = list(QUIET_CLUSTER)
    defaults = {k: dask.config.get(k) for k in keys}
    assert defaults["distributed.admin.tick.interval"] == "20ms" and defaults != QUIET_CLUSTER
    for config, want in ((QUIET_CLUSTER, QUIET_CLUSTER), (NO_PROFILE, {**defaults, **NO_PROFILE})):
        cluster = local_cluster(1, config=config)
        try:
            with Client(cluster) as client:
                seen = client.run(lambda: {k: dask.config.get(k) for k in keys})
                assert list(seen.values()) == [want]
                # The scheduler's event-loop check runs at the cluster's interval.
                tick = cluster.scheduler.periodic_callbacks["tick"].callback_time
                assert tick == 1000 * dask.utils.parse_timedelta(want["distributed.admin.tick.interval"])   # ms
        finally:
            close_cluster(cluster)


def test_the_dashboard_is_opt_in(tmp_path):
    import urllib.error
    import urllib.request

    from arm_graph.sweep_dask import close_cluster, local_cluster

    for dashboard in (None, "127.0.0.1:0"):
        cluster = local_cluster(1, dashboard)
        try:
            if dashboard is None:   # the scheduler's HTTP server (health, metrics) has no dashboard
                with pytest.raises(urllib.error.HTTPError, match="404"):
                    urllib.request.urlopen(cluster.dashboard_link, timeout=60)
                continue
            with urllib.request.urlopen(cluster.dashboard_link, timeout=60) as page:   # bokeh serves it
                assert page.status == 200 and b"Dask" in page.read()
        finally:
            close_cluster(cluster)
    assert main([str(write_spec(tmp_path / "s.yaml", SMALL)), "--out", str(tmp_path / "o"), "--serial",
                 "--dashboard"]) == 2


def test_bad_worker_count_is_refused(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    assert main([str(spec), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert main([str(spec), "--out", str(tmp_path / "o"), "--workers", "2", "--serial"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "--workers" in err[0] and "not allowed with" in err[1]
    assert not (tmp_path / "o").exists()


def test_bad_runs_per_task_is_refused(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    assert main([str(spec), "--out", str(tmp_path / "o"), "--runs-per-task", "0"]) == 2
    assert main([str(spec), "--out", str(tmp_path / "o"), "--runs-per-task", "2", "--serial"]) == 2
    assert main([str(spec), "--out", str(tmp_path / "o"), "--runs-per-task", "two"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[:2] == ["arm_sweep: error: --runs-per-task must be at least 1, got 0",
                       "arm_sweep: error: --runs-per-task needs Dask (not --serial)"], err
    assert len(err) == 3 and "--runs-per-task: invalid int value: 'two'" in err[2], err
    assert not (tmp_path / "o").exists()


def test_restart_runs_only_the_missing_runs(serial_sweep, tmp_path, capsys):
    """Two results lost (their lines removed, one more cut in half as a kill would): the restart runs those three."""
    _, spec, serial_out = serial_sweep
    out = tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--serial"]) == 0
    lines = (out / "runs.jsonl").read_text().splitlines(keepends=True)
    kept = "".join(lines[2:-1])
    (out / "runs.jsonl").write_text(kept + lines[-1][:40])
    capsys.readouterr()
    assert main([str(spec), "--out", str(out), "--serial"]) == 0
    assert "(3 run now, 5 from" in capsys.readouterr().err
    text = (out / "runs.jsonl").read_text()
    assert text.startswith(kept) and len(text.splitlines()) == 5 + 1 + 3   # the torn line stays, ignored
    assert (out / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes()
    capsys.readouterr()
    assert main([str(spec), "--out", str(out), "--serial"]) == 0          # nothing left to run
    assert "(0 run now, 8 from" in capsys.readouterr().err


PLUGIN = '''
"""Test controllers: one raises on sample 3; one waits at sample 3, one kills its process there, while a
marker file exists."""
import os
import time

from nn_controllers.pid import Pid
from nn_controllers.registry import register


@register
class Raising(Pid):
    name = "raising_pid"

    def step(self, obs):
        if obs.k == 3:
            raise ValueError("raised on purpose at sample 3")
        return super().step(obs)


@register
class Blocking(Pid):
    name = "blocking_pid"

    def step(self, obs):
        deadline = time.monotonic() + 120.0
        while obs.k == 3 and os.path.exists(os.environ["ARM_SWEEP_TEST_BLOCK"]) and time.monotonic() < deadline:
            time.sleep(0.01)
        return super().step(obs)


@register
class Dying(Pid):
    name = "dying_pid"

    def step(self, obs):
        if obs.k == 3 and os.path.exists(os.environ["ARM_SWEEP_TEST_DIE"]):
            os._exit(17)
        return super().step(obs)
'''


def _plugin(tmp_path, controllers):
    (tmp_path / "sweep_test_plugin.py").write_text(textwrap.dedent(PLUGIN))
    spec = {"sweep": 1, "imports": ["sweep_test_plugin"],
            "base": {"scenario": "step", "controller": "pid", "duration": 0.3},
            "axes": {"controller": controllers, "pid.kp": [800.0, 1000.0, 1200.0]}}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
               ARM_SWEEP_TEST_DIE=str(tmp_path / "die"), ARM_SWEEP_TEST_BLOCK=str(tmp_path / "block"),
               # no retries: a run that kills its worker is given up at once (Dask's default retries it 3 times)
               DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")
    return write_spec(tmp_path / "plugin.yaml", spec), env


def _clean_table(spec, env, tmp_path) -> bytes:
    """The ``results.csv`` of ``spec`` swept serially, uninterrupted, into ``tmp_path/clean``."""
    clean = subprocess.run([ARM_SWEEP, str(spec), "--out", str(tmp_path / "clean"), "--serial"],
                           capture_output=True, text=True, env=env, timeout=300)
    assert clean.returncode == 0, clean.stderr
    return (tmp_path / "clean" / "results.csv").read_bytes()


def _started_until_stored(cmd, env, out: Path, runs: int) -> subprocess.Popen:
    """``cmd`` started as from a terminal, returned once ``runs`` runs are in ``OUT/runs.jsonl`` (or it
    ended, or two minutes passed). A suite started in the background (`make test &`, nohup) hands
    its children SIGINT ignored, and Python then never raises KeyboardInterrupt: restored here."""
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while len(stored(out)) < runs and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    return proc


def _unblocked_restart_finishes(cmd, env, tmp_path, out: Path, stored_before: int, clean: bytes) -> None:
    """After an interrupt left ``stored_before`` of 6 runs stored (the rest pending): with the block
    marker gone, the same command runs only the rest and gives the uninterrupted table."""
    assert [r["status"] for r in rows(out)] == ["finished"] * stored_before + ["pending"] * (6 - stored_before)
    (tmp_path / "block").unlink()
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"({6 - stored_before} run now, {stored_before} from" in again.stderr
    assert (out / "results.csv").read_bytes() == clean


def test_a_failed_run_is_a_row_and_the_sweep_goes_on(tmp_path):
    spec, env = _plugin(tmp_path, ["pid", "raising_pid"])
    r = subprocess.run([ARM_SWEEP, str(spec), "--out", str(tmp_path / "out"), "--serial"], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 1, r.stderr
    table = rows(tmp_path / "out")
    assert [t["status"] for t in table] == ["finished"] * 3 + ["error"] * 3
    assert all(t["error"] == "ValueError: raised on purpose at sample 3" for t in table[3:])
    assert table[0]["rms_ee_error"] and not table[3]["rms_ee_error"]


def test_a_dying_worker_loses_only_its_runs_and_a_restart_completes_them(tmp_path):
    spec, env = _plugin(tmp_path, ["pid", "dying_pid"])
    (tmp_path / "die").write_text("")
    out = tmp_path / "out"
    cmd = [ARM_SWEEP, str(spec), "--out", str(out), "--workers", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 1, first.stderr
    table = rows(out)
    lost = [t for t in table if t["status"] == "lost"]
    # Lost: the dying runs, and at most the runs that were in flight on a worker as it died.
    assert all(t["status"] in ("finished", "lost") for t in table)
    assert any(t["status"] == "finished" for t in table)
    assert {t["key"] for t in table if t["controller"] == "dying_pid"} <= {t["key"] for t in lost}
    assert all("KilledWorker" in t["error"] for t in lost)
    assert sorted(stored(out)) == sorted(t["key"] for t in table if t["status"] == "finished")
    (tmp_path / "die").unlink()
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stderr
    assert f"({len(lost)} run now, {6 - len(lost)} from" in second.stderr
    assert [t["status"] for t in rows(out)] == ["finished"] * 6
    # The restarted runs are the runs of a clean serial sweep.
    assert (out / "results.csv").read_bytes() == _clean_table(spec, env, tmp_path)


def test_a_dying_worker_loses_every_run_of_its_task(tmp_path):
    """Tasks of two runs: [pid 800, pid 1000], [pid 1200, dying 800], [dying 1000, dying 1200]. The
    task that dies takes pid 1200 with it, finished or not (a task's results come back together),
    and the error names the task; a restart runs the lost runs again, each its configuration's alone."""
    from arm_graph.sweep_dask import task_key

    spec, env = _plugin(tmp_path, ["pid", "dying_pid"])
    (tmp_path / "die").write_text("")
    out = tmp_path / "out"
    cmd = [ARM_SWEEP, str(spec), "--out", str(out), "--workers", "1", "--runs-per-task", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 1, first.stderr
    table = rows(out)
    assert [t["controller"] for t in table] == ["pid"] * 3 + ["dying_pid"] * 3
    keys = [t["key"] for t in table]
    tasks = [task_key(keys[i:i + 2]) for i in (0, 2, 4)]
    assert [t["status"] for t in table[2:]] == ["lost"] * 4
    # The first task finished, unless the worker died before it had said so (then it is lost too).
    for i, t in enumerate(table):
        if t["status"] == "lost":
            assert t["error"].startswith(f"KilledWorker: Attempted to run task '{tasks[i // 2]}'"), (i, t["error"])
    lost = sum(t["status"] == "lost" for t in table)
    assert sorted(stored(out)) == sorted(t["key"] for t in table if t["status"] == "finished")
    (tmp_path / "die").unlink()
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stderr
    assert f"({lost} run now, {6 - lost} from" in second.stderr
    assert (out / "results.csv").read_bytes() == _clean_table(spec, env, tmp_path)


def test_sweep_bench_at_tiny_sizes(monkeypatch):
    """make bench's sweep rows still compute: sane numbers and a complete table, no timing asserted."""
    from arm_graph import sweep_bench

    counted, dask_cpu = [], sweep_bench._dask_cpu
    monkeypatch.setattr(sweep_bench, "_dask_cpu", lambda client, runs, runs_per_task=None:
                        counted.append(dask_cpu(client, runs, runs_per_task)) or counted[-1])
    with sweep_bench._Clusters((1, 2)) as clusters:
        tp = sweep_bench.throughput(count=2, passes=1, duration=0.05, clusters=clusters)
        oh = sweep_bench.overhead(count=2, passes=1, duration=0.05, clusters=clusters)
    # The 1-worker row's CPU is every process's (workers, client, scheduler), not the passes' own.
    assert len(counted) == 4 and oh["worker_1_cpu_s"] == counted[-1] / 2
    assert tp["workers_2_cpu_per_run_s"] == counted[1] / 2 and tp["workers_2_single_cpu_per_run_s"] == counted[2] / 2
    for key in ("serial_runs_per_s", "workers_1_runs_per_s", "workers_2_runs_per_s", "speedup_2",
                "serial_cpu_per_run_s", "workers_2_cpu_per_run_s", "workers_2_single_runs_per_s",
                "serial_here_runs_per_s", "serial_here_slowdown"):
        assert tp[key] > 0, key
    # Two runs: a task of one on either cluster, as run_many chose.
    assert (tp["workers_1_runs_per_task"], tp["workers_2_runs_per_task"], oh["worker_1_runs_per_task"]) == (1, 1, 1)
    for key in ("direct_s", "serial_s", "worker_1_s", "direct_cpu_s", "serial_cpu_s"):
        assert oh[key] > 0, key
    cs = sweep_bench.cluster_settings(count=2, rounds=1, idle=0.2)
    assert cs["quiet_speedup"] > 0 and cs["defaults_speedup"] > 0
    assert cs["quiet_idle_cpu"] > 0 and cs["defaults_idle_cpu"] > 0
    # A pass run in a process of its own (sweep_bench._Plain) reports that process's CPU, not this one's.
    assert sweep_bench._interleaved({"elsewhere": lambda: 0.25}, 2)["elsewhere"][1] == 0.25
    assert sweep_bench.markdown(tp, oh).count("\n| ") == 9
    table = sweep_bench.markdown(tp, oh, cs)
    assert table.count("\n| ") == 10 and "QUIET_CLUSTER" in table and "goal" in table and "one run a task" in table and "own process" in table
    assert tp["pool_speedup_2"] > 0


def test_ctrl_c_then_restart_completes_the_sweep(tmp_path):
    """SIGINT mid-sweep (while a run waits on a marker file): exit 130, the finished runs stay;
    the same command runs only the rest and gives the table of an uninterrupted sweep."""
    spec, env = _plugin(tmp_path, ["pid", "blocking_pid"])
    clean = _clean_table(spec, env, tmp_path)
    (tmp_path / "block").write_text("")
    out = tmp_path / "out"
    cmd = [ARM_SWEEP, str(spec), "--out", str(out), "--serial"]
    proc = _started_until_stored(cmd, env, out, 3)
    assert proc.poll() is None, proc.communicate()[1]   # the 4th run (blocking_pid) waits: mid-sweep
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted: 3 of 6 runs stored" in err
    _unblocked_restart_finishes(cmd, env, tmp_path, out, 3, clean)


def test_ctrl_c_on_dask_keeps_the_finished_tasks_and_a_restart_runs_the_rest(tmp_path):
    """SIGINT while a task of two runs waits on a marker (tasks [pid 800, pid 1000], [pid 1200,
    blocking 800], [blocking 1000, blocking 1200] on one worker): exit 130 soon, the first task's two
    runs stored, no worker left behind; the same command runs the other four and gives the table of
    an uninterrupted sweep."""
    import psutil

    spec, env = _plugin(tmp_path, ["pid", "blocking_pid"])
    clean = _clean_table(spec, env, tmp_path)
    (tmp_path / "block").write_text("")
    out = tmp_path / "out"
    cmd = [ARM_SWEEP, str(spec), "--out", str(out), "--workers", "1", "--runs-per-task", "2"]
    proc = _started_until_stored(cmd, env, out, 2)
    time.sleep(0.5)   # the second task is on the worker, blocked in its second run
    assert proc.poll() is None, proc.communicate()[1]
    children = psutil.Process(proc.pid).children(recursive=True)   # the worker, and what spawned it
    assert children
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted: 2 of 6 runs stored" in err, err
    _, alive = psutil.wait_procs(children, timeout=30)
    assert not alive, alive
    _unblocked_restart_finishes(cmd, env, tmp_path, out, 2, clean)


def test_an_unknown_metric_is_refused_before_any_run(tmp_path):
    # A misspelt --metric gave a sweep without plots and exit 0 (issue 19).
    out = tmp_path / "out"
    spec = Path(__file__).resolve().parents[2] / "docs" / "sweeps" / "forgetting_noise.yaml"
    r = subprocess.run([ARM_SWEEP, str(spec), "--out", str(out),
                        "--serial", "--metric", "rms_ee_eror"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    [line] = r.stderr.strip().splitlines()
    assert line.startswith("arm_sweep: error: --metric rms_ee_eror: not a metric of the runs; known: ") \
        and "rms_ee_error" in line, line
    assert not out.exists()
