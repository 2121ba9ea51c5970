"""``make bench`` (sweeps): throughput of :mod:`.sweep` serial and on 1 and 2 Dask workers, and
the runner's overhead per run against calling the engine directly.

* throughput: the same ``runs`` runs (``unknown_load`` under control 2, one
  forgetting factor each) serially and on a LocalCluster of 1 and of 2
  workers, in runs per second. The cluster is started and each worker warmed
  up (one run) before the clock starts (the start-up time is reported apart),
  taking turns in every pass with 2 workers given one run a task (the runner
  before it grouped runs into tasks: :func:`.sweep.default_runs_per_task`) and
  the floor: the same runs on a bare ``ProcessPoolExecutor(2)`` (what two
  processes get from the machine at the time, without Dask).
  Goal: 2 workers at >= 1.7x serial (on a 2-core machine).
* overhead: ``short`` runs of 0.2 s (``step``, PID) called directly
  (controllers built, :func:`arm_runtime.engine.run_closed_loop`, :func:`.experiment.run_metrics`), through
  the serial runner with its result store (:func:`.sweep.sweep_results`), and
  on one Dask worker; the added time per run, as a share of the direct run,
  in CPU time (serial; the machine's other load does not inflate it) and in
  wall time. Goal: <= 10 % serial.
* cluster settings: 2 workers on the runner's LocalCluster (its periodic checks
  slowed, :data:`.sweep_dask.QUIET_CLUSTER`) against 2 on one with Dask's own
  intervals, one cluster open at a time, by turns; and each cluster's idle CPU.

The serial passes (and the direct runs) run in a process of their own, as
``arm_sweep --serial`` does, not beside the clusters' scheduler threads in this
one (:class:`_Plain`).

``--sweep-demo SPEC`` instead times one whole ``arm_sweep`` sweep (e.g.
``docs/sweeps/demo_1000.yaml``, 1,000 runs) into a fresh folder. Medians over
``--passes``; the machine's other load counts in every number (said in the
report). A tool, not a test: the suite smoke-tests it at tiny sizes.
"""
from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import load_scenario

from .experiment import run_metrics, with_duration
from .sweep import default_runs_per_task, execute, run_many, sweep_results
from .sweep_spec import RunSpec, Sweep

GOAL_SPEEDUP = 1.7
GOAL_OVERHEAD = 0.10


def throughput_runs(count: int, duration: float | None = None) -> list[RunSpec]:
    """``count`` distinct runs of unknown_load under mrac2 (forgetting factors 0.9 .. 0.999)."""
    return [RunSpec(scenario="unknown_load", controller="mrac2", duration=duration,
                    params=(("forgetting", float(f)),)) for f in np.linspace(0.9, 0.999, count)]


def short_runs(count: int, duration: float = 0.2) -> list[RunSpec]:
    """``count`` distinct short runs of step under PID (proportional gains 800 .. 1200)."""
    return [RunSpec(scenario="step", controller="pid", duration=duration, params=(("kp", float(k)),))
            for k in np.linspace(800.0, 1200.0, count)]


def direct(runs) -> None:
    """The engine called directly, as a script would (each scenario loaded once): controllers
    built, the closed loop, the metrics - what each run of a sweep does, without the runner."""
    plant = PlantConfig()
    scenarios = {name: load_scenario(name) for name in {r.scenario for r in runs}}
    for r in runs:
        scenario = with_duration(scenarios[r.scenario], r.duration, plant.control_period)
        controllers = build_controllers(r.controller, joint_names(scenario.joints), plant.control_period, None,
                                        dict(r.params))
        log = run_closed_loop(scenario, controllers, plant)
        run_metrics(log, scenario.name, r.controller, r.band)


def _sweep_of(runs) -> Sweep:
    return Sweep(name="bench", axes=(), repeats=1, runs=tuple(runs))


def _serial_pass(runs) -> float:
    """:func:`.sweep.run_many` of ``runs`` serially, as ``arm_sweep --serial`` runs them; its CPU seconds."""
    c = time.process_time()
    run_many(runs, serial=True)
    return time.process_time() - c


def _direct_pass(runs) -> float:
    """:func:`direct` of ``runs``; its CPU seconds."""
    c = time.process_time()
    direct(runs)
    return time.process_time() - c


def _runner_pass(runs) -> float:
    """The serial runner with its result store (:func:`.sweep.sweep_results`) on ``runs``, into a
    fresh folder; its CPU seconds."""
    c = time.process_time()
    with tempfile.TemporaryDirectory(prefix="arm_sweep_bench_") as tmp:
        sweep_results(_sweep_of(runs), Path(tmp), serial=True)
    return time.process_time() - c


class _Plain:
    """A process of its own (spawned: no thread of this one's), for the passes that run in one process.

    Beside the LocalClusters, whose schedulers and nannies run threads in this process, a serial
    pass here runs slower than the same pass in a process of its own (the bench's "serial in the
    bench's own process" row), which flattered every ratio to serial until 2026-12-21;
    ``arm_sweep --serial`` has no cluster beside it.
    """

    def __enter__(self):
        import multiprocessing

        self.pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        self.pool.submit(_serial_pass, short_runs(1, duration=0.05)).result()   # started, imports warm
        return self

    def __exit__(self, *exc):
        self.pool.shutdown()

    def run(self, body, runs) -> float:
        return self.pool.submit(body, runs).result()


def _interleaved(bodies: dict, passes: int) -> dict:
    """Median wall and CPU seconds of each body, the bodies taking turns in every pass so that a
    change in the machine's other load hits them alike. CPU is this process's, unless the body
    returns a float: the CPU seconds of the process it ran in (:class:`_Plain`)."""
    wall = {name: [] for name in bodies}
    cpu = {name: [] for name in bodies}
    for _ in range(passes):
        for name, body in bodies.items():
            w, c = time.perf_counter(), time.process_time()
            elsewhere = body()
            wall[name].append(time.perf_counter() - w)
            cpu[name].append(elsewhere if isinstance(elsewhere, float) else time.process_time() - c)
    return {name: (float(np.median(wall[name])), float(np.median(cpu[name])), float(np.min(wall[name])))
            for name in bodies}


class _Clusters:
    """LocalClusters of the given sizes, open side by side, each worker warmed up by one run
    (``config``: :func:`.sweep_dask.local_cluster`'s; None: the runner's own)."""

    def __init__(self, sizes, config=None):
        self.sizes = sizes
        self.config = config

    def __enter__(self):
        from distributed import Client

        from .sweep_dask import local_cluster

        self.clusters, self.clients, self.startup = {}, {}, {}
        try:
            for n in self.sizes:
                start = time.perf_counter()
                self.clusters[n] = local_cluster(n) if self.config is None else local_cluster(n, config=self.config)
                self.clients[n] = Client(self.clusters[n])
                self.clients[n].wait_for_workers(n)
                run_many(short_runs(n, duration=0.05), client=self.clients[n])
                self.startup[n] = time.perf_counter() - start
        except BaseException:
            self.__exit__()   # the clusters already started, not left running
            raise
        return self

    def __exit__(self, *exc):
        from .sweep_dask import close_cluster

        for n in reversed(self.sizes):  # the first cluster restores the log levels it silenced: last
            if n in self.clients:
                self.clients[n].close()
            if n in self.clusters:
                close_cluster(self.clusters[n])


def _dask_cpu(client, runs, runs_per_task=None) -> float:
    """CPU seconds the runs cost on Dask: every worker process plus this one (client and, for a
    LocalCluster, the scheduler) - what the machine's other load does not inflate."""
    before = client.run(time.process_time)
    here = time.process_time()
    run_many(runs, client=client, runs_per_task=runs_per_task)
    here = time.process_time() - here
    after = client.run(time.process_time)
    return here + sum(after[w] - before[w] for w in after if w in before)


class _Open:
    """Clusters opened by the caller: entered and left without closing them."""

    def __init__(self, clusters):
        self.clusters = clusters

    def __enter__(self):
        return self.clusters

    def __exit__(self, *exc):
        pass


def throughput(count: int = 24, passes: int = 3, duration: float | None = None, clusters=None) -> dict:
    """Runs per second serial and on 1 and 2 workers, the same runs (``clusters``: open
    :class:`_Clusters` of sizes 1 and 2 to use; default: new ones)."""
    runs = throughput_runs(count, duration)
    out = {"runs": count, "passes": passes, "cpus": os.cpu_count(), "load_before": os.getloadavg()[0]}
    with (_Clusters((1, 2)) if clusters is None else _Open(clusters)) as c, ProcessPoolExecutor(2) as pool, \
            _Plain() as plain:
        list(pool.map(execute, short_runs(2, duration=0.05)))  # the pool's processes started and warm
        plain.run(_serial_pass, runs[:1])   # imports and caches warm, as the workers are
        run_many(runs[:1], serial=True)
        timed = _interleaved({"serial": lambda: plain.run(_serial_pass, runs),
                              "serial_here": lambda: run_many(runs, serial=True),
                              "workers_1": lambda: run_many(runs, client=c.clients[1]),
                              "workers_2": lambda: run_many(runs, client=c.clients[2]),
                              "workers_2_single": lambda: run_many(runs, client=c.clients[2], runs_per_task=1),
                              "pool_2": lambda: list(pool.map(execute, runs))}, passes)
        out.update({f"workers_{n}_startup_s": c.startup[n] for n in (1, 2)})
        out["serial_cpu_per_run_s"] = timed["serial"][1] / count
        for n in (1, 2):
            out[f"workers_{n}_cpu_per_run_s"] = _dask_cpu(c.clients[n], runs) / count
        out["workers_2_single_cpu_per_run_s"] = _dask_cpu(c.clients[2], runs, runs_per_task=1) / count
    for key, (wall, _, best) in timed.items():
        out[f"{key}_s"], out[f"{key}_runs_per_s"], out[f"{key}_best_s"] = wall, count / wall, best
    out["speedup_1"] = out["serial_s"] / out["workers_1_s"]
    out["speedup_2"] = out["serial_s"] / out["workers_2_s"]
    out["speedup_2_single"] = out["serial_s"] / out["workers_2_single_s"]
    out["serial_here_slowdown"] = out["serial_here_s"] / out["serial_s"]
    for n in (1, 2):  # what run_many chose: the LocalCluster's n single-threaded workers
        out[f"workers_{n}_runs_per_task"] = default_runs_per_task(count, n)
    # The best pass of each: the least disturbed by the other load (as timeit takes the minimum).
    out["speedup_1_best"] = out["serial_best_s"] / out["workers_1_best_s"]
    out["speedup_2_best"] = out["serial_best_s"] / out["workers_2_best_s"]
    # The floor: what two plain processes get from this machine now, without Dask.
    out["pool_speedup_2"] = out["serial_s"] / out["pool_2_s"]
    out["pool_speedup_2_best"] = out["serial_best_s"] / out["pool_2_best_s"]
    return out


def overhead(count: int = 50, passes: int = 3, duration: float = 0.2, clusters=None) -> dict:
    """Seconds per short run: direct, through the serial runner (with its result store), on one
    worker; wall time, and for the two in one process also CPU time (which the machine's other
    load does not inflate)."""
    runs = short_runs(count, duration)
    with (_Clusters((1,)) if clusters is None else _Open(clusters)) as c, _Plain() as plain:
        plain.run(_direct_pass, runs[:1])
        timed = _interleaved({"direct": lambda: plain.run(_direct_pass, runs),
                              "serial": lambda: plain.run(_runner_pass, runs),
                              "worker_1": lambda: run_many(runs, client=c.clients[1])}, passes)
        worker_cpu = _dask_cpu(c.clients[1], runs) / count
    out = {"runs": count, "duration": duration, "passes": passes,
           "worker_1_runs_per_task": default_runs_per_task(count, 1)}
    for key, (wall, cpu, best) in timed.items():
        out[f"{key}_s"], out[f"{key}_cpu_s"], out[f"{key}_best_s"] = wall / count, cpu / count, best / count
    # Every process's CPU, not the passes' (which, on Dask, is the client's and the scheduler's only).
    out["worker_1_cpu_s"] = worker_cpu
    out["serial_overhead"] = out["serial_s"] / out["direct_s"] - 1.0
    out["serial_cpu_overhead"] = out["serial_cpu_s"] / out["direct_cpu_s"] - 1.0
    out["worker_1_overhead"] = out["worker_1_s"] / out["direct_s"] - 1.0
    out["worker_1_cpu_overhead"] = out["worker_1_cpu_s"] / out["direct_cpu_s"] - 1.0
    out["serial_best_overhead"] = out["serial_best_s"] / out["direct_best_s"] - 1.0
    out["worker_1_best_overhead"] = out["worker_1_best_s"] / out["direct_best_s"] - 1.0
    return out


def _idle_cpu(client, seconds: float) -> float:
    """The CPU of a cluster's processes (this one, with its scheduler and nannies, and every worker)
    while it runs nothing for ``seconds``, as a share of one core."""
    before, here = client.run(time.process_time), time.process_time()
    time.sleep(seconds)
    here, after = time.process_time() - here, client.run(time.process_time)
    return (here + sum(after[w] - before[w] for w in after if w in before)) / seconds


def cluster_settings(count: int = 24, rounds: int = 4, idle: float = 2.0) -> dict:
    """2 workers on the runner's LocalCluster (:data:`.sweep_dask.QUIET_CLUSTER`) against one with
    Dask's own intervals (:data:`.sweep_dask.NO_PROFILE`), one cluster open at a time, the two by
    turns for ``rounds`` rounds: each pass of ``count`` runs against the serial pass (in a process
    of its own) right after it, the median of those ratios; and each cluster's idle CPU."""
    from .sweep_dask import NO_PROFILE, QUIET_CLUSTER

    runs = throughput_runs(count)
    settings = {"quiet": QUIET_CLUSTER, "defaults": NO_PROFILE}
    speedups = {name: [] for name in settings}
    idle_cpu = {name: [] for name in settings}
    with _Plain() as plain:
        plain.run(_serial_pass, runs[:1])
        for i in range(rounds):
            for name in (list(settings) if i % 2 == 0 else list(reversed(settings))):
                with _Clusters((2,), settings[name]) as c:
                    client = c.clients[2]
                    idle_cpu[name].append(_idle_cpu(client, idle))
                    start = time.perf_counter()
                    run_many(runs, client=client)
                    on_dask = time.perf_counter() - start
                    start = time.perf_counter()
                    plain.run(_serial_pass, runs)
                    speedups[name].append((time.perf_counter() - start) / on_dask)
    out = {"runs": count, "rounds": rounds, "idle_s": idle}
    for name in settings:
        out[f"{name}_speedup"] = float(np.median(speedups[name]))
        out[f"{name}_idle_cpu"] = float(np.median(idle_cpu[name]))
    return out


def sweep_demo(spec: Path, workers: int | None = None) -> dict:
    """Wall time of one whole ``arm_sweep SPEC`` into a new folder (cluster start-up included)."""
    with tempfile.TemporaryDirectory(prefix="arm_sweep_demo_") as tmp:
        cmd = [str(Path(sys.executable).with_name("arm_sweep")), str(spec), "--out", str(Path(tmp) / "out"),
               "--quiet"] + ([] if workers is None else ["--workers", str(workers)])
        load = os.getloadavg()[0]
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - start
        rows = (Path(tmp) / "out" / "results.csv").read_text().count("\n") - 1 if done.returncode in (0, 1) else 0
    return {"spec": str(spec), "workers": workers or os.cpu_count(), "runs": rows, "wall_s": wall,
            "load_before": load,
            "exit": done.returncode, "stderr": done.stderr[-2000:]}


def markdown(tp: dict, oh: dict, cs: dict | None = None) -> str:
    ok = lambda good: "met" if good else "**not met**"  # noqa: E731
    ms = lambda x: f"{1e3 * x:.2f} ms"  # noqa: E731
    lines = ["| sweep measurement | median of passes | best pass | goal |", "|---|---|---|---|",
             f"| runs/s serial ({tp['runs']} runs of unknown_load, mrac2; {tp['passes']} passes) | "
             f"{tp['serial_runs_per_s']:.2f} | {tp['runs'] / tp['serial_best_s']:.2f} | |",
             f"| the same serial runs in the bench's own process, beside its two clusters (the serial row "
             f"until 2026-12-21) | {tp['serial_here_runs_per_s']:.2f} = {tp['serial_here_slowdown']:.2f}x the "
             f"serial row's time | {tp['runs'] / tp['serial_here_best_s']:.2f} | what the clusters' threads cost a "
             "process beside them |",
             f"| runs/s on 1 Dask worker ({tp['workers_1_runs_per_task']} runs a task; cluster start "
             f"{tp['workers_1_startup_s']:.1f} s, not counted) | "
             f"{tp['workers_1_runs_per_s']:.2f} = {tp['speedup_1']:.2f}x serial | "
             f"{tp['speedup_1_best']:.2f}x serial | |",
             f"| runs/s on 2 Dask workers ({tp['workers_2_runs_per_task']} runs a task; cluster start "
             f"{tp['workers_2_startup_s']:.1f} s, not counted) | "
             f"{tp['workers_2_runs_per_s']:.2f} = {tp['speedup_2']:.2f}x serial | "
             f"{tp['speedup_2_best']:.2f}x serial | >= {GOAL_SPEEDUP}x serial: median "
             f"{ok(tp['speedup_2'] >= GOAL_SPEEDUP)}, best {ok(tp['speedup_2_best'] >= GOAL_SPEEDUP)} |",
             f"| the same, one run a task (`--runs-per-task 1`, the runner before 2026-12-21) | "
             f"{tp['workers_2_single_runs_per_s']:.2f} = {tp['speedup_2_single']:.2f}x serial | "
             f"{tp['runs'] / tp['workers_2_single_best_s']:.2f} runs/s | what grouping the runs saves |",
             f"| floor: the same runs on a bare ProcessPoolExecutor(2), no Dask | "
             f"{tp['pool_2_runs_per_s']:.2f} = {tp['pool_speedup_2']:.2f}x serial | "
             f"{tp['pool_speedup_2_best']:.2f}x serial | what 2 processes can get from the machine now |",
             f"| CPU per run, all processes: serial / 1 worker / 2 workers / 2 workers, one run a task | "
             f"{ms(tp['serial_cpu_per_run_s'])} / {ms(tp['workers_1_cpu_per_run_s'])} / "
             f"{ms(tp['workers_2_cpu_per_run_s'])} / {ms(tp['workers_2_single_cpu_per_run_s'])} | | "
             "what Dask adds per run, in CPU time |",
             f"| overhead per {oh['duration']:g} s run ({oh['runs']} runs), serial runner (with its result store) "
             f"vs the engine called directly | wall {100 * oh['serial_overhead']:+.1f} % of {ms(oh['direct_s'])}; "
             f"CPU {100 * oh['serial_cpu_overhead']:+.1f} % of {ms(oh['direct_cpu_s'])} | "
             f"wall {100 * oh['serial_best_overhead']:+.1f} % of {ms(oh['direct_best_s'])} | "
             f"<= {100 * GOAL_OVERHEAD:g} %: median {ok(oh['serial_overhead'] <= GOAL_OVERHEAD)}, "
             f"CPU {ok(oh['serial_cpu_overhead'] <= GOAL_OVERHEAD)}, best "
             f"{ok(oh['serial_best_overhead'] <= GOAL_OVERHEAD)} |",
             f"| overhead per {oh['duration']:g} s run, 1 Dask worker ({oh['worker_1_runs_per_task']} runs a "
             "task) vs the engine called directly | "
             f"wall {100 * oh['worker_1_overhead']:+.1f} %; CPU (worker + client + scheduler) "
             f"{100 * oh['worker_1_cpu_overhead']:+.1f} % | wall {100 * oh['worker_1_best_overhead']:+.1f} % | |"]
    if cs is not None:
        lines.append(
            f"| 2 Dask workers, the runner's cluster settings (`sweep_dask.QUIET_CLUSTER`) against Dask's own "
            f"intervals, one cluster open at a time ({cs['rounds']} rounds by turns, {cs['runs']} runs a pass) | "
            f"{cs['quiet_speedup']:.2f}x against {cs['defaults_speedup']:.2f}x serial | | idle, all the "
            f"cluster's processes: {100 * cs['quiet_idle_cpu']:.1f} % against {100 * cs['defaults_idle_cpu']:.1f} % "
            "of a core |")
    lines.append(f"\n{tp['cpus']} CPUs; 1-minute load average {tp['load_before']:.1f} when the throughput "
                 "passes began (other processes share the cores: every number counts their load).")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.sweep_bench", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=24, help="throughput runs (default %(default)s)")
    ap.add_argument("--short-runs", type=int, default=50, help="overhead runs (default %(default)s)")
    ap.add_argument("--passes", type=int, default=3, help="timed passes, median (default %(default)s)")
    ap.add_argument("--sweep-demo", type=Path, metavar="SPEC", help="time this whole sweep instead")
    ap.add_argument("--workers", type=int, default=None, help="--sweep-demo: workers (default: one per core)")
    ap.add_argument("--out", type=Path, default=None, help="also write the results as JSON here")
    args = ap.parse_args(argv)
    if args.sweep_demo is not None:
        res = sweep_demo(args.sweep_demo, args.workers)
        print(f"| {res['runs']}-run sweep ({args.sweep_demo}), {res['workers']} workers | "
              f"{res['wall_s']:.0f} s wall ({res['runs'] / res['wall_s']:.2f} runs/s; load average "
              f"{res['load_before']:.1f} at the start) | |")
        if res["exit"] not in (0, 1):
            print(res["stderr"], file=sys.stderr)
    else:
        res = {"throughput": throughput(args.runs, args.passes), "overhead": overhead(args.short_runs, args.passes),
               "cluster_settings": cluster_settings(args.runs)}
        print(markdown(res["throughput"], res["overhead"], res["cluster_settings"]), end="")
    if args.out is not None:
        args.out.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
