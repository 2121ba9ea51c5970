"""Issue 25's table: every goal row of ``make bench`` side by side, each with its goal.

The rows read the results of :func:`arm_graph.bench.run_all`; :func:`whole_runs`
adds the one measurement of its own: a whole in-process run of the composite
task, set-up included, as ``arm_experiment`` and every sweep run pay it
(loading the scenario, the plant's and the controllers' construction with
their parameter files and networks, the run).
"""
from __future__ import annotations

import math
import time

import numpy as np

from arm_graph.bench_floor import BOUND_SHARE

SCENARIO = "composite"
GOAL_REALTIME_FACTOR = 100.0
GOAL_FLOOR_RATIO = 2.5
# The adaptive sliding-mode law of Sec. 5 with its gains from NN_p (and, with ``source: nn``, its
# model from NN_a/NN_b).
VSC_NN = {"gain_source": "nn", "adaptive": True, "c": 0.6}

# (label, controller, overrides) of the whole-run rows.
WHOLE_RUNS = (("pid", "pid", None), ("mrac2", "mrac2", None), ("dnn", "dnn", None),
              ("adaptive vsc with NN_p", "vsc", VSC_NN),
              ("adaptive vsc with NN_a/NN_b and NN_p", "vsc", {**VSC_NN, "source": "nn"}))


def whole_run(controller: str, overrides=None, scenario: str = SCENARIO) -> tuple[float, float, int]:
    """Wall seconds of one whole run, set-up included, the seconds it simulated and its steps."""
    from arm_runtime.engine import build_controllers, run_closed_loop
    from stanford_arm_sim.dh import joint_names
    from stanford_arm_sim.plant import PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    t0 = time.perf_counter()
    sc = load_scenario(scenario)
    config = PlantConfig().validate()
    controllers = build_controllers(controller, joint_names(sc.joints), config.control_period, overrides=overrides)
    log = run_closed_loop(sc, controllers, config)
    dt = time.perf_counter() - t0
    if log.status != "finished":
        raise RuntimeError(f"whole run of {scenario} under {controller} ended {log.status}: {log.message}")
    return dt, (len(log.t) - 1) * config.control_period, len(log.t) - 1


def whole_runs(runs: int = 5, scenario: str = SCENARIO, floor=None, floor_steps: int = 1) -> dict:
    """Each of :data:`WHOLE_RUNS` ``runs`` times, interleaved (the first, which imports and loads caches,
    left out of the median but reported): the median multiple of real time.

    ``floor``: a pass of the bare-ABA floor (:func:`arm_graph.bench_paired.timed`; ``floor_steps``
    control steps' worth), timed by turns with the runs, one pass beside each run, before it and after
    it in turn: ``floor_ratio`` is the median over a row's runs of the run's time per step, set-up
    included, against its floor pass's, and ``floor_us_per_step`` says how fast the host ran while
    the row was measured."""
    out = {label: {"controller": c, "times": [], "ratios": [], "floor_steps_us": []} for label, c, _ in WHOLE_RUNS}
    turn = 0
    for _ in range(runs + 1):
        for label, controller, over in WHOLE_RUNS:
            floor_first = floor is not None and turn % 2 == 1
            floor_wall = floor()[0] if floor_first else None
            dt, simulated, steps = whole_run(controller, over, scenario)
            if floor is not None and not floor_first:
                floor_wall = floor()[0]
            turn += 1
            r = out[label]
            r["times"].append(dt)
            r["simulated_seconds"], r["steps"] = simulated, steps
            if floor is not None:
                per_floor_step = floor_wall / floor_steps
                r["ratios"].append(dt / steps / per_floor_step)
                r["floor_steps_us"].append(per_floor_step * 1e6)
    for r in out.values():
        first, rest = r["times"][0], r["times"][1:]
        r.update(runs=len(rest), first_run_seconds=first, median_seconds=float(np.median(rest)),
                 realtime_factor=r["simulated_seconds"] / float(np.median(rest)))
        ratios, floors = r.pop("ratios")[1:], r.pop("floor_steps_us")[1:]
        if ratios:
            r.update(floor_ratio=float(np.median(ratios)), floor_us_per_step=float(np.median(floors)))
    return out


def _floor_text(r: dict, period: float) -> str:
    """What a row timed by turns with its bare-ABA floor (``floor_ratio``) says about the host; ``period``
    is its control period."""
    return (f"{r['floor_ratio']:.2f}x the bare-ABA floor timed by turns with it, {r['floor_us_per_step']:.1f} us a "
            f"step: {GOAL_REALTIME_FACTOR:.0f}x needs a host whose floor is at most "
            f"{1e6 * period / GOAL_REALTIME_FACTOR / r['floor_ratio']:.1f} us a step")


def _rounds(row: dict, field: str, unit: str) -> str:
    """The row's rounds (arm_graph.bench.graph_rows), when there were several: each one's ``field``."""
    rounds = row.get("rounds") or []
    if len(rounds) < 2:
        return ""
    return f", the median of {len(rounds)} rounds ({', '.join(f'{r[field]:.2f}{unit}' for r in rounds)})"


def goal_rows(res: dict) -> list[tuple[str, str, str, str]]:
    """(measure, now, goal, met) of every row of the issue's table; ``now`` is "not measured" where a
    measurement is missing from ``res`` (the realtime run is not one of them)."""
    rows = []

    def add(label, value, fmt, goal_text, ok, why="", bound=None):
        """``bound``: the share of the row's time its measured floor needs (arm_graph.bench_floor); a row
        that misses its goal is bound by the floor where that share is at least BOUND_SHARE."""
        if value is None or not math.isfinite(value):
            rows.append((label, f"not measured{': ' + why if why else ''}", goal_text, "-"))
        elif ok(value):
            rows.append((label, fmt(value), goal_text, "yes"))
        elif bound is not None and bound >= BOUND_SHARE:
            rows.append((label, fmt(value), goal_text, f"bound by the wire ({bound:.0%} of its time)"))
        else:
            rows.append((label, fmt(value), goal_text, "**no**"
                         + (f" (the wire's floor is {bound:.0%} of its time)" if bound is not None else "")))

    # The reference is the bench's SingleThreadedExecutor ping-pong, measured in each row's own
    # window, just before the row (arm_graph.bench.graph_rows); the nodes' EventsExecutor's round trip
    # is in the measurements' table.
    for key, label, goal in (("lockstep", "lockstep graph, separate processes, without the recorder", 0.6),
                             ("lockstep_recorded", "the same with the recorder writing a bag, as users run it "
                                                   "(composite)", 0.5),
                             ("lockstep_composed", "composed graph", 0.8)):
        r = res.get(key) or {}
        floor = r.get("floor")
        add(label, r.get("pingpong_ratio"),
            lambda x, r=r, f=floor: f"{r['steps_per_second']:.0f} steps/s = {x:.2f}x a round trip "
            f"({r['round_trips_per_second']:.0f}/s, measured just before it)" + _rounds(r, "pingpong_ratio", "x")
            + (f"; its messages between bare rclpy nodes: {f['steps_per_second']:.0f} steps/s" if f else ""),
            f">= {goal}x a bare two-process rclpy round trip", lambda x, g=goal: x >= g, bound=r.get("floor_share"))
    sup = res.get("lockstep_supervised") or {}
    add("three MRAC joints + rule supervisor", sup.get("unsupervised_ratio"),
        lambda x: f"keeps {x:.2f} of the MRAC graph's rate" + _rounds(sup, "unsupervised_ratio", "")
        + (f" (its floor keeps {sup['floor_unsupervised_ratio']:.2f} of the MRAC floor's"
           + (f"; of the other ways to supervise, the best floor keeps "
              f"{max(x for t, x in sup['traffic_floor_ratios'].items() if t != 'graph'):.2f}"
              if len(sup.get("traffic_floor_ratios", {})) > 1 else "") + ")"
           if "floor_unsupervised_ratio" in sup else ""),
        ">= 0.8", lambda x: x >= 0.8, bound=sup.get("floor_share"))
    lp = res.get("in_process") or {}
    add("in-process closed loop / bare Pinocchio ABA floor", lp.get("floor_ratio"),
        lambda x: f"{x:.2f}x, runs and floor passes by turns, the median of {lp['floor_pairs']} pairs"
        + (f" (timed apart: {lp['floor_ratio_apart']:.2f}x)" if "floor_ratio_apart" in lp else ""),
        f"<= {GOAL_FLOOR_RATIO}x", lambda x: x <= GOAL_FLOOR_RATIO)
    for key, label in (("in_process_dnn", "in process, three dnn joints"),
                       ("in_process_vsc_nn", "in process, three adaptive vsc joints with NN_p"),
                       ("in_process_vsc_all_nn", "in process, three adaptive vsc joints with NN_a/NN_b and NN_p")):
        r = res.get(key) or {}
        add(label, r.get("realtime_factor"), lambda x, r=r: f"{x:.1f}x real time" + (
            f" ({_floor_text(r, r['substeps'] * r['integration_step'])})" if "floor_ratio" in r else ""),
            f">= {GOAL_REALTIME_FACTOR:.0f}x real time", lambda x: x >= GOAL_REALTIME_FACTOR)
    peer = res.get("mujoco_peer") or {}
    add("the plant's RK4 step", peer.get("ratio"),
        lambda x: f"{x:.2f}x MuJoCo's RK4 on the same URDF ({peer['plant_us_per_rk4_step']:.1f} vs "
                  f"{peer['mujoco_us_per_rk4_step']:.1f} us a step, {peer['substeps']} a call as the plant steps; "
                  f"one step a call: {peer['ratio_one_step']:.2f}x)", "<= 1.0x", lambda x: x <= 1.0, peer.get("error", ""))
    whole = res.get("whole_runs", {})
    for label, _, _ in WHOLE_RUNS:
        w = whole.get(label)
        add(f"a whole in-process run of the composite task, set-up included: {label}",
            w["realtime_factor"] if w else None,
            lambda x, w=w: f"{x:.1f}x real time ({w['median_seconds'] * 1e3:.0f} ms a run"
                           + (f"; {_floor_text(w, w['simulated_seconds'] / w['steps'])}" if "floor_ratio" in w else "")
                           + ")",
            f">= {GOAL_REALTIME_FACTOR:.0f}x real time", lambda x: x >= GOAL_REALTIME_FACTOR)
    return rows


def markdown(res: dict) -> str:
    m = res.get("machine", {})
    load = m.get("loadavg_start")
    head = (f"Machine: {m.get('nproc', m.get('cpus'))} CPUs (nproc); load average at the start "
            f"{' / '.join(f'{x:.2f}' for x in load)} (1, 5, 15 min)" if load else "Machine: load average not read")
    if m.get("steal_share") is not None:
        head += f"; steal {100 * m['steal_share']:.1f} % of the CPUs' time during the run (/proc/stat)"
    out = [head, "", "| measure | now | goal | met |", "| --- | --- | --- | --- |"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in goal_rows(res)]
    return "\n".join(out)
