"""``make bench``: how fast the closed loop runs, in process and on the graph, side by side.

One run measures, each against its own floor:

1. the in-process closed loop (:func:`arm_runtime.engine.run_closed_loop`,
   3-joint plant, one PID per joint) as a multiple of real time, and its time
   per control step as a multiple of the bare ``pinocchio.aba`` calls the RK4
   needs for that step (4 per substep), the two timed by turns in one window
   (:mod:`arm_graph.bench_paired`); for comparison the hand-written
   integrator alone and a textbook ``f(t, x)`` RK4 with ``np.concatenate``;
2. the lockstep graph (``arm_launch --mode lockstep``), multi-process and
   ``--composed``, in steps per second and as a fraction of a bare rclpy
   publish/subscribe round trip between two processes (ping-pong) measured
   just before it, each beside its floor, in rounds (:func:`graph_rows`); the
   supervised row also beside the floors of the other ways to supervise
   (:data:`arm_graph.bench_floor.SUPERVISED_TRAFFIC`);
3. the realtime graph at T = 10 ms: deadline misses and period jitter, next
   to the machine's own floor (a bare Python loop sleeping to 10 ms deadlines);
4. the update time of every registered controller type on real observations;
5. issue 25's goal rows side by side (:mod:`arm_graph.bench_goals`): besides the
   above, the lockstep graph recording a bag as users run it, whole in-process
   runs with their set-up (:func:`arm_graph.bench_goals.whole_runs`) and the
   plant's RK4 step beside MuJoCo's on the same URDF (:mod:`arm_graph.bench_peer`);
6. the cost of each per-sample message type (:mod:`arm_graph.bench_messages`).

Timings are medians over runs or passes (and, in process, also by CPU time,
which does not count the time other processes had the core). Every ROS
measurement runs on a DDS domain of its own (distinct ``ROS_DOMAIN_ID``,
localhost-only discovery). ``--quick`` scales every size by 1/6 (realtime
10 s instead of 60 s). This is a tool, not a test: the test suite only
smoke-tests these functions with tiny sizes.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from arm_graph import bench_floor, bench_goals, bench_messages, bench_paired, bench_peer
from arm_graph.bench_goals import GOAL_FLOOR_RATIO, GOAL_REALTIME_FACTOR, SCENARIO, VSC_NN

# Domains 215..232 are outside the ranges the launcher (1..101) and the tests (1..200) draw from.
DOMAIN_RANGE = range(215, 233)


# -- sizes ---------------------------------------------------------------------
def sizes(scale: float = 1.0) -> dict:
    """Every measurement's size at ``scale`` (1 = the full benchmark, 1/6 = ``--quick``)."""
    return {
        "inprocess_seconds": 3.0 * scale,
        "floor_seconds": 1.0 * scale,
        "naive_seconds": 1.0 * scale,
        "controller_steps": max(5, int(round(1080 * scale))),
        "pingpong_exchanges": max(10, int(round(2000 * scale))),
        "pingpong_warmup": max(5, int(round(200 * scale))),
        "lockstep_duration": max(0.1, round(12.0 * scale, 2)),
        "realtime_duration": max(0.2, round(60.0 * scale, 2)),
        "sleep_jitter_duration": max(0.1, round(10.0 * scale, 2)),
        "train_dnn_passes": max(1, int(round(20 * min(scale, 1.0)))),
        "peer_seconds": 1.0 * scale,
        "message_repeats": max(5, int(round(600 * scale))),
        "message_warmup": max(2, int(round(60 * scale))),
        "whole_runs": max(1, int(round(7 * scale))),
        "graph_rounds": max(1, int(round(3 * scale))),
    }


def ros_env(domain_id: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return env


def cpu_times() -> list[int] | None:
    """The machine's CPU time so far, in ticks, from ``/proc/stat``'s ``cpu`` line: user, nice,
    system, idle, iowait, irq, softirq, steal (None where there is no such file)."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu" or len(fields) < 9:
        return None
    return [int(x) for x in fields[1:9]]


def steal_share(start: list[int] | None, end: list[int] | None) -> float | None:
    """The share of the CPUs' time between two :func:`cpu_times` that the hypervisor gave to other
    guests (``steal``): a load the load average does not count, which slows every row alike."""
    if not start or not end:
        return None
    total = sum(end) - sum(start)
    return (end[7] - start[7]) / total if total > 0 else None


def pick_domains(count: int, base: int | None = None) -> list[int]:
    """``count`` distinct domain ids: ``base, base+1, ...`` or drawn from :data:`DOMAIN_RANGE`, each claimed as
    the tests claim theirs (:func:`arm_graph.launcher.claim_domain`: held until this process ends), so that two
    benchmarks on one machine never share a domain."""
    from arm_graph.launcher import claim_domain

    if base is not None:
        return [base + i for i in range(count)]
    return [claim_domain(DOMAIN_RANGE.start, DOMAIN_RANGE.stop - 1) for _ in range(count)]


# -- 1. in process -------------------------------------------------------------
def _joint_names():
    from stanford_arm_sim.dh import ARM_JOINTS
    return ARM_JOINTS


def inprocess_loop(seconds: float = 3.0, scenario: str = SCENARIO, controller: str = "pid",
                   overrides: dict | None = None) -> dict:
    """Repeat ``run_closed_loop`` for about ``seconds`` of (timed) wall time, by turns with passes of
    its floor.

    Building the controllers (a YAML read) is outside the timing; the plant's
    construction inside ``run_closed_loop`` is inside (about 1 ms a run). A
    floor pass is the bare ``pin.aba`` calls of a control step (4 x substeps)
    on each state of a first, untimed run; runs and floor passes alternate
    (:func:`arm_graph.bench_paired.alternate`), so ``floor_ratio`` (the
    median of the pairs' ratios) compares the loop with the bare ABA calls in
    one window, and ``floor_us_per_step`` tells how fast the host ran during
    this row. The per-step figures are medians over runs; ``_log`` is the
    last run's log (not JSON).
    """
    from arm_runtime.engine import build_controllers, run_closed_loop
    from stanford_arm_sim.plant import PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    sc = load_scenario(scenario)
    config = PlantConfig()
    names = _joint_names()
    logs = []

    def run() -> tuple[float, float]:
        controllers = build_controllers(controller, names, config.control_period, overrides=overrides)
        c0, t0 = time.thread_time(), time.perf_counter()
        log = run_closed_loop(sc, controllers, config)
        dt, dc = time.perf_counter() - t0, time.thread_time() - c0
        if log.status != "finished":
            raise RuntimeError(f"in-process run of {scenario} ended {log.status}: {log.message}")
        if logs and len(log.t) != len(logs[0].t):
            raise RuntimeError(f"the runs of {scenario} took different numbers of steps")
        logs[:] = [log]
        return dt, dc

    run()
    inputs = trajectory_inputs(logs[0])
    steps_per_run = len(logs[0].t) - 1
    floor = bench_paired.timed(bare_aba_pass(inputs, 4 * config.substeps))
    p = bench_paired.alternate(run, floor, steps_per_run, len(inputs), seconds)
    median = float(np.median(p.a))
    steps = p.pairs * steps_per_run
    return {"scenario": scenario, "controller": controller, "runs": p.pairs, "steps": steps,
            "simulated_seconds": steps * config.control_period, "wall_seconds": float(p.a.sum()) * steps_per_run,
            "realtime_factor": config.control_period / median,
            "us_per_step": median * 1e6, "us_per_step_min": float(p.a.min()) * 1e6,
            "cpu_us_per_step": float(np.median(p.a_cpu)) * 1e6,
            "floor_ratio": p.ratio(), "floor_ratio_cpu": p.ratio_cpu(), "floor_ratio_min": p.ratio_best(),
            "floor_us_per_step": float(np.median(p.b)) * 1e6, "floor_pairs": p.pairs,
            "substeps": config.substeps, "integration_step": config.integration_step, "_log": logs[0]}


def dnn_equilibrium_iterations(scenario: str = SCENARIO) -> dict:
    """Fixed-point iterations per step of the dnn controllers' equilibrium solves, over one run.

    Per joint and sample, the iterations of NN_phi's and NN_psi's solves (the
    nets relax from their previous equilibria); median, p99 and max over all.
    """
    from arm_runtime.engine import build_controllers, run_closed_loop
    from stanford_arm_sim.plant import PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    config = PlantConfig()
    controllers = build_controllers("dnn", _joint_names(), config.control_period)
    per_solve: list[int] = []

    class Recording:
        """The dnn controller of one joint, recording its nets' iterations after each step."""

        def __init__(self, law):
            self.law, self.joints, self.centralized = law, law.joints, False

        def reset(self, obs):
            self.law.reset(obs)

        def step(self, obs):
            out = self.law.step(obs)
            per_solve.extend((self.law.model.phi_net.iterations, self.law.model.psi_net.iterations))
            return out

    log = run_closed_loop(load_scenario(scenario), [Recording(c) for c in controllers], config)
    it = np.array(per_solve, dtype=float)
    failures = sum(c.model.equilibrium_failures for c in controllers)
    return {"scenario": scenario, "status": log.status, "solves": int(it.size),
            "median": float(np.median(it)), "p99": float(np.percentile(it, 99)), "max": int(it.max()),
            "failures": int(failures)}


def train_dnn_time(passes: int = 20) -> dict:
    """Wall time of ``arm_train_dnn``'s whole regeneration (data run, both kinds of nets), in process."""
    from arm_runtime import train_dnn

    config = train_dnn.config_from(passes=passes, static_passes=passes)
    t0, c0 = time.perf_counter(), time.process_time()
    train_dnn.render(train_dnn.build_document(config))
    return {"passes": passes, "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0}


def trajectory_inputs(log) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q_k, v_k, tau applied over [k, k+1)) of every step of a logged run: the ABA's real inputs."""
    n = len(log.t) - 1
    return [(np.array(log.position[k]), np.array(log.velocity[k]), np.array(log.effort[k + 1]))
            for k in range(n) if np.all(np.isfinite(log.effort[k + 1]))]


def _repeat_timed(body, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Call ``body()`` (one pass) until ``seconds`` have passed; wall and CPU seconds of each pass.

    Every timing in this module is reported as the median over passes (or
    runs): robust to the other processes of a shared machine, and the same
    statistic for a loop and its floor. The CPU time (this thread's) does not
    count the time other processes had the core; on a busy machine the ratios
    by CPU time are the ones to trust.
    """
    body()   # warm-up
    times: list[float] = []
    cpu: list[float] = []
    total = 0.0
    while not times or total < seconds:
        c0, t0 = time.thread_time(), time.perf_counter()
        body()
        dt = time.perf_counter() - t0
        cpu.append(time.thread_time() - c0)
        times.append(dt)
        total += dt
    return np.array(times), np.array(cpu)


def bare_aba_pass(inputs, repeats: int = 1):
    """``pass_()``: ``repeats`` bare ``pin.aba`` calls on each of ``inputs``, on a fresh 3-joint arm model
    (no payload, no friction); the loop does nothing but call ``aba(model, data, q, v, tau)`` on
    preallocated float64 arrays."""
    import pinocchio as pin
    from stanford_arm_sim.arm import StanfordArm

    arm = StanfordArm(joints=3)
    model, data, aba = arm.model, arm.data, pin.aba

    def pass_() -> None:
        for _ in range(repeats):
            for q, v, tau in inputs:
                aba(model, data, q, v, tau)
    return pass_


def aba_floor(inputs, substeps: int, seconds: float = 1.0) -> dict:
    """The bare ``pin.aba`` calls (:func:`bare_aba_pass`): time per call on the trajectory's inputs, and
    per control step."""
    times, cpu = _repeat_timed(bare_aba_pass(inputs), seconds)
    per_call = float(np.median(times)) / len(inputs)
    calls_per_step = 4 * substeps
    return {"aba_calls": len(times) * len(inputs), "us_per_aba": per_call * 1e6, "aba_per_step": calls_per_step,
            "us_per_step": per_call * calls_per_step * 1e6,
            "us_per_step_min": float(times.min()) / len(inputs) * calls_per_step * 1e6,
            "cpu_us_per_step": float(np.median(cpu)) / len(inputs) * calls_per_step * 1e6}


def _time_integrator(integrate, inputs, substeps: int, h: float, seconds: float) -> dict:
    """``integrate(model, data, q, v, tau, h, substeps)`` over one control period from each logged state."""
    from stanford_arm_sim.arm import StanfordArm

    arm = StanfordArm(joints=3)
    model, data = arm.model, arm.data

    def one_pass():
        for q, v, tau in inputs:
            integrate(model, data, q, v, tau, h, substeps)

    times, cpu = _repeat_timed(one_pass, seconds)
    return {"us_per_step": float(np.median(times)) / len(inputs) * 1e6,
            "us_per_step_min": float(times.min()) / len(inputs) * 1e6,
            "cpu_us_per_step": float(np.median(cpu)) / len(inputs) * 1e6}


def integrator_only(inputs, substeps: int, h: float, seconds: float = 1.0) -> dict:
    """The project's :func:`rk4_hold` alone, one control period from each logged state."""
    from stanford_arm_sim.integrator import rk4_hold

    return _time_integrator(rk4_hold, inputs, substeps, h, seconds)


def naive_rk4_hold(model, data, q, v, tau, h, substeps):
    """The textbook way: a generic RK4 on the stacked state ``x = [q, v]`` of ``x' = f(t, x)``."""
    import pinocchio as pin

    n = len(q)

    def f(t, x):
        return np.concatenate([x[n:], pin.aba(model, data, x[:n], x[n:], tau)])

    def rk4_step(f, t, x, dt):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    x = np.concatenate([q, v])
    t = 0.0
    for _ in range(substeps):
        x = rk4_step(f, t, x, h)
        t += h
    return x[:n], x[n:]


def naive_rk4(inputs, substeps: int, h: float, seconds: float = 1.0) -> dict:
    """:func:`naive_rk4_hold`, one control period from each logged state."""
    return _time_integrator(naive_rk4_hold, inputs, substeps, h, seconds)


def dynamical_network(passes: int = 3) -> dict:
    """The dynamical network of Sec. 4.2 on Example 4.4's identification (Chen's plant, 400 samples):
    equilibrium iterations per solve (median, p99, max, failures) and time per evaluation and per LMS step.

    NN_phi (3 inputs, 2 nodes, taught y(k+1)) and NN_psi (3 inputs, 3 nodes, taught the plant's constant
    psi = 1.2) start at ``W = B = I``, ``c = 0.1`` and learn with mu = 0.1 for ``passes`` passes; every
    solve of both nets is counted; then one pass of evaluations alone is timed."""
    from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig, lms_step

    k = np.arange(1, 401)
    r = np.pi * k / 4.0
    u = 0.2 * (np.sin(0.5 * r) + np.cos(2 * r) + np.sin(3 * r) ** 2 + np.cos(4 * r) ** 3 + np.cos(5 * r)
               + np.sin(20 * r))
    y = np.zeros(401)
    for i in range(400):
        y[i + 1] = 0.8 * np.sin(2.0 * y[i]) + 1.2 * u[i]
    Z = [[y[i], y[i - 1], y[i - 2]] for i in range(2, 400)]
    nets = [DynamicalNetwork.identity(DynamicalConfig(3, n), c=[0.1] * n) for n in (2, 3)]
    eqs = [n.equilibrium() for n in nets]
    lms = LmsConfig(0.1, 0.1, 0.0)
    its, learn_time, steps = [], 0.0, 0
    for _ in range(passes):
        for i, z in enumerate(Z):
            t0 = time.perf_counter()
            for n, eq in zip(nets, eqs):
                lms_step(n, eq, z, y[i + 3] if n is nets[0] else 1.2, lms)
                its.append(eq.iterations)
            learn_time += time.perf_counter() - t0
            steps += 2
    eval_time, evals = 0.0, 0
    t0 = time.perf_counter()
    for z in Z:
        for n, eq in zip(nets, eqs):
            n.output(z, eq)
    eval_time = time.perf_counter() - t0
    evals = 2 * len(Z)
    its = np.array(its)
    return {"solves": int(its.size), "failures": int(sum(eq.failures for eq in eqs)),
            "iterations_median": float(np.median(its)), "iterations_p99": float(np.percentile(its, 99)),
            "iterations_max": int(its.max()), "us_per_eval": 1e6 * eval_time / evals,
            "us_per_lms_step": 1e6 * learn_time / steps}


def controller_update_times(steps: int = 1080, scenario: str = SCENARIO, names=None,
                            overrides: dict | None = None) -> dict:
    """Time of ``step()`` of every registered controller type on the observations of a closed loop.

    Each type runs ``scenario`` in closed loop with itself (again from the
    start while fewer than ``steps`` samples were timed); every ``step()`` call
    is timed on its own. ``us_per_joint`` is a call's time divided by the
    joints it commands (3 for a centralized law); ``us_per_sample`` is all the
    controllers of one sample together. A type that fails is reported with its
    error instead of numbers.
    """
    from nn_controllers.registry import controller_names
    from arm_runtime.engine import build_controllers
    from stanford_arm_sim.plant import ArmSimulation, PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    sc = load_scenario(scenario)
    config = PlantConfig()
    joint_names = _joint_names()
    out = {}
    for name in (controller_names() if names is None else names):
        try:
            timed: list[float] = []       # seconds per step() call
            per_sample: list[float] = []
            n_ctrl = joints_per = 0
            while len(per_sample) < steps:
                controllers = build_controllers(name, joint_names, config.control_period, overrides=overrides)
                n_ctrl, joints_per = len(controllers), len(controllers[0].joints)
                sim = ArmSimulation(sc, config)
                obs = sim.observe()
                for c in controllers:
                    c.reset(obs)
                u = np.empty(sc.joints)
                fresh = 0
                while not sim.done and len(per_sample) < steps:
                    obs = sim.observe()
                    sample = 0.0
                    for c in controllers:
                        t0 = time.perf_counter()
                        effort = c.step(obs).effort
                        dt = time.perf_counter() - t0
                        timed.append(dt)
                        sample += dt
                        u[list(c.joints)] = effort
                    per_sample.append(sample)
                    fresh += 1
                    if not np.all(np.isfinite(u)):
                        break
                    sim.advance(u)
                if fresh == 0:
                    raise RuntimeError("no sample could be timed")
            calls = np.array(timed) * 1e6
            out[name] = {"controllers": n_ctrl, "joints_per_controller": joints_per, "calls": len(calls),
                         "us_per_call": float(calls.mean()), "us_per_call_median": float(np.median(calls)),
                         "us_per_joint": float(calls.mean()) / joints_per,
                         "us_per_sample": float(np.mean(per_sample)) * 1e6}
        except Exception as exc:  # a draft law must not take the whole benchmark down
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
    return out


VSC_VARIANTS = {"vsc (adaptive)": {"adaptive": True, "c": 0.6}, "vsc (adaptive, NN_p)": VSC_NN,
                "vsc (adaptive, NN_a/NN_b + NN_p)": {**VSC_NN, "source": "nn"}}


def vsc_training_time(scale: float = 1.0) -> dict:
    """Wall time of the training of NN_a, NN_b (identification) and of NN_p (general data and learning,
    then specialized); at ``scale`` < 1 with fewer passes and epochs (the bundled weights use the defaults)."""
    from arm_runtime import train_vsc

    id_passes = max(1, int(round(train_vsc.ID_PASSES * scale)))
    t0 = time.perf_counter()
    train_vsc.train_identifiers(passes=id_passes)
    t_id = time.perf_counter() - t0
    epochs = max(1, int(round(train_vsc.GENERAL_EPOCHS * scale)))
    passes = max(1, int(round(train_vsc.SPECIALIZED_PASSES * scale)))
    _, _, timings, _ = train_vsc.train(general_epochs=epochs, passes=passes)
    return {"id_passes": id_passes, "id_s": t_id, "general_epochs": epochs, "passes": passes,
            "general_s": timings["general_s"], "total_s": timings["total_s"]}


# -- 2. ping-pong: the bare rclpy round trip -------------------------------------
PING_TOPIC, PONG_TOPIC = "/bench/ping", "/bench/pong"
RESULT_PREFIX = "BENCH_RESULT "


def _make_executor(kind: str):
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def events_executor_available() -> bool:
    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
    except ImportError:
        return False
    return True


def _pingpong_role(role: str, exchanges: int, warmup: int, timeout: float, executor_kind: str = "single") -> int:
    """One side of the ping-pong, in its own process (``--role ping|pong``).

    Both sides use what the graph's nodes use: an executor spun with
    ``spin_once`` (``single``: the SingleThreadedExecutor of
    :mod:`arm_interfaces.node_runtime`; ``events``: rclpy's C++ EventsExecutor),
    the graph's data QoS (reliable, volatile, depth 1000) and JointState
    messages built by :func:`arm_interfaces.messages.joint_state`.
    The ping sends sample i (stamped i ms) with 3 positions, velocities and
    efforts; the pong answers with a one-joint command with the same stamp,
    as a controller does; the ping sends i+1 from the answer's callback.
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from arm_interfaces import topics
    from arm_interfaces.messages import joint_state, stamp_ns
    from arm_interfaces.node_runtime import StopFlag
    from arm_interfaces.ros_qos import qos_profile

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    stop.install()
    qos = qos_profile(topics.DATA_QOS)
    names = _joint_names()
    node = Node(f"bench_{role}")
    executor = _make_executor(executor_kind)
    executor.add_node(node)
    code = 0
    try:
        if role == "pong":
            pub = node.create_publisher(JointState, PONG_TOPIC, qos)

            def answer(msg):
                pub.publish(joint_state(names[:1], stamp_ns(msg.header.stamp), [], [], [msg.effort[0]]))

            node.create_subscription(JointState, PING_TOPIC, answer, qos)
            while not stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
            return 0

        pub = node.create_publisher(JointState, PING_TOPIC, qos)
        total = warmup + exchanges
        state = {"next": 0, "sent_at": 0.0, "t0": None, "t1": None}
        lat = np.empty(exchanges)
        q, v, e = np.array([0.1, 0.9, 0.6]), np.zeros(3), np.array([1.0, 2.0, 3.0])

        def send(i):
            state["sent_at"] = time.perf_counter()
            pub.publish(joint_state(names, i * 1_000_000, q, v, e))

        def reply(msg):
            i = stamp_ns(msg.header.stamp) // 1_000_000
            if i != state["next"]:
                return   # an answer to a resent ping
            now = time.perf_counter()
            if i >= warmup:
                lat[i - warmup] = now - state["sent_at"]
            if i == warmup - 1:
                state["t0"] = now
            state["next"] = i + 1
            if i + 1 == total:
                state["t1"] = now
            else:
                send(i + 1)

        sub = node.create_subscription(JointState, PONG_TOPIC, reply, qos)
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
            if stop or time.monotonic() > deadline:
                raise RuntimeError("the pong never matched")
            executor.spin_once(timeout_sec=0.02)
        send(0)
        resends = 0
        while state["t1"] is None:
            if stop or time.monotonic() > deadline:
                raise RuntimeError(f"ping-pong did not finish within {timeout} s (at {state['next']} of {total})")
            executor.spin_once(timeout_sec=0.1)
            if time.perf_counter() - state["sent_at"] > 0.5:
                # A ping sent before the pong's side had matched us: send it again.
                resends += 1
                send(state["next"])
        wall = state["t1"] - state["t0"]
        result = {"executor": executor_kind, "exchanges": exchanges, "warmup": warmup, "wall_seconds": wall,
                  "round_trips_per_second": exchanges / wall, "us_per_round_trip": wall / exchanges * 1e6,
                  "latency_p50_us": float(np.percentile(lat, 50) * 1e6),
                  "latency_p99_us": float(np.percentile(lat, 99) * 1e6), "resends": resends}
        print(RESULT_PREFIX + json.dumps(result), flush=True)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        code = 1
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def ping_pong(domain_id: int, exchanges: int = 2000, warmup: int = 200, timeout: float = 120.0,
              executor: str = "single") -> dict:
    """Round trips per second between two rclpy processes on ``domain_id`` (see :func:`_pingpong_role`)."""
    env = ros_env(domain_id)
    base = [sys.executable, "-m", "arm_graph.bench", "--exchanges", str(exchanges), "--warmup", str(warmup),
            "--timeout", str(timeout), "--executor", executor, "--role"]
    out = bench_messages.pair_result(base + ["pong"], base + ["ping"], env, timeout, RESULT_PREFIX, "ping-pong")
    out["domain_id"] = domain_id
    return out


# -- 2, 3. the graph -------------------------------------------------------------
def graph_run(domain_id: int, mode: str = "lockstep", composed: bool = False, duration: float | None = None,
              scenario: str = SCENARIO, controller: str = "pid", timeout: float | None = None,
              supervisor: str | None = None, bag: bool = False) -> dict:
    """``arm_launch --quiet --mode MODE [--composed] [--bag]`` as a subprocess; the simulator's metrics.

    ``bag``: the recorder writes the run into a bag (in a temporary folder), as every user run records."""
    if timeout is None:
        timeout = 120.0 + 10.0 * (duration or 10.0)
    with tempfile.TemporaryDirectory(prefix="arm_bench_") as tmp:
        metrics_file = Path(tmp) / "metrics.json"
        cmd = [sys.executable, "-m", "arm_graph.launcher", "--quiet", "--mode", mode, "--scenario", scenario,
               "--controller", controller, "--metrics-out", str(metrics_file), "--isolated", "--domain-id", str(domain_id)]
        if not composed:   # a composed graph runs in the launcher's process; the subprocess timeout below bounds it
            cmd += ["--timeout", str(timeout)]
        if duration is not None:   # a throughput probe: a shortened scenario may drop its events
            cmd += ["--duration", str(duration), "--drop-late-events"]
        if composed:
            cmd.append("--composed")
        if supervisor:
            cmd += ["--supervisor", supervisor]
        if bag:
            cmd += ["--bag", str(Path(tmp) / "bag")]
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, env=ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        try:
            output, _ = proc.communicate(timeout=timeout + 30)
        except subprocess.TimeoutExpired:
            bench_messages.stop(proc, 30.0)
            output, _ = proc.communicate()
            raise RuntimeError(f"{' '.join(cmd[2:])} did not end within {timeout + 30} s:\n{output[-3000:]}")
        elapsed = time.monotonic() - t0
        if proc.returncode != 0 or not metrics_file.exists():
            raise RuntimeError(f"{' '.join(cmd[2:])} failed (exit {proc.returncode}):\n{output[-3000:]}")
        m = json.loads(metrics_file.read_text())
    keep = ("scenario", "mode", "steps", "status", "wall_time", "steps_per_second", "deadline_misses",
            "stale_commands", "rejected_commands", "resends", "period_jitter_p99", "period_jitter_max")
    out = {k: m[k] for k in keep if k in m}
    out.update(composed=composed, domain_id=domain_id, process_seconds=elapsed, controller=controller,
               supervisor=supervisor, bag=bag)
    return out


# The lockstep rows: (key, composed, recorded, controller, supervisor). The supervised row follows
# the unsupervised MRAC row it is a fraction of.
GRAPH_ROWS = (("lockstep", False, False, "pid", None), ("lockstep_recorded", False, True, "pid", None),
              ("lockstep_composed", True, False, "pid", None), ("lockstep_mrac", False, False, "mrac2", None),
              ("lockstep_supervised", False, False, "mrac2", "rules"))
# The ways to supervise whose floors the supervised row is shown beside (bench_floor.SUPERVISED_TRAFFIC).
OTHER_SUPERVISED_TRAFFIC = tuple(t for t in bench_floor.SUPERVISED_TRAFFIC if t != "graph")


def graph_rows(s: dict, pp_domain: int, row_domains, floor_domains, progress=print) -> dict:
    """Every lockstep row of :data:`GRAPH_ROWS` in ``s["graph_rounds"]`` rounds. In each round each row
    is one window: the bare round trip (:func:`ping_pong`), the row, its floor
    (:func:`arm_graph.bench_floor.floor_run`), back to back, so that the two sides of each of its
    ratios are measured at the same time; the supervised row's ratio is to the MRAC row just before it.

    A shared virtual machine's speed drifts several-fold within an hour (its ``steal``, which the load
    average does not show: docs/performance.md); a round trip measured once, minutes before a row, made
    that drift part of the row's ratio. Each row is its round with the median ratio (the lower of the two
    middle ones for an even count), with every round's numbers in ``rounds``."""
    rounds = s["graph_rounds"]
    floor_steps = max(10, int(round(s["lockstep_duration"] / 0.01)))
    per: dict[str, list[dict]] = {key: [] for key, *_ in GRAPH_ROWS}
    for i in range(rounds):
        for (key, composed, bag, controller, sup), dom, fdom in zip(GRAPH_ROWS, row_domains, floor_domains):
            progress(f"{key} (round {i + 1} of {rounds}: the round trip, {s['lockstep_duration']} s of {SCENARIO} "
                     f"under {controller}{' + ' + sup if sup else ''} on domain {dom}, its floor of {floor_steps} "
                     f"steps on domain {fdom}) ...")
            pp = ping_pong(pp_domain, s["pingpong_exchanges"], s["pingpong_warmup"])
            r = graph_run(dom, "lockstep", composed, s["lockstep_duration"], controller=controller, supervisor=sup,
                          bag=bag)
            f = bench_floor.floor_run(fdom, floor_steps, controller, composed=composed, supervised=bool(sup),
                                      recorded=bag)
            r.update(round_trips_per_second=pp["round_trips_per_second"], floor=f,
                     pingpong_ratio=r["steps_per_second"] / pp["round_trips_per_second"],
                     floor_share=bench_floor.share(r["steps_per_second"], f))
            if sup:
                # The other ways to supervise, on the bare wire in the same window (no node behind them).
                r["traffic_floors"] = {t: bench_floor.floor_run(fdom, floor_steps, controller, supervised=True,
                                                                traffic=t)["steps_per_second"]
                                       for t in OTHER_SUPERVISED_TRAFFIC}
            per[key].append(r)
    for sup_r, mrac_r in zip(per["lockstep_supervised"], per["lockstep_mrac"]):
        mrac_floor = mrac_r["floor"]["steps_per_second"]
        sup_r["unsupervised_ratio"] = sup_r["steps_per_second"] / mrac_r["steps_per_second"]
        sup_r["floor_unsupervised_ratio"] = sup_r["floor"]["steps_per_second"] / mrac_floor
        sup_r["traffic_floor_ratios"] = {"graph": sup_r["floor_unsupervised_ratio"]} | {
            t: v / mrac_floor for t, v in sup_r.pop("traffic_floors").items()}
    out = {}
    for key, runs in per.items():
        by = "unsupervised_ratio" if key == "lockstep_supervised" else "pingpong_ratio"
        row = dict(sorted(runs, key=lambda r: r[by])[(len(runs) - 1) // 2])
        row["median_of"] = by
        row["rounds"] = [{k: r[k] for k in ("steps_per_second", "round_trips_per_second", "pingpong_ratio",
                                            "floor_share", "unsupervised_ratio", "floor_unsupervised_ratio",
                                            "traffic_floor_ratios")
                          if k in r} | {"floor_steps_per_second": r["floor"]["steps_per_second"]} for r in runs]
        if key == "lockstep_supervised":
            # Each way's own median over the rounds: each round's ratio is within its window.
            row["traffic_floor_ratios"] = {t: float(np.median([r["traffic_floor_ratios"][t] for r in runs]))
                                           for t in bench_floor.SUPERVISED_TRAFFIC}
        out[key] = row
    return out


def sleep_jitter(seconds: float = 10.0, period: float = 0.01) -> dict:
    """The machine's own timer floor: a bare Python loop sleeping to absolute deadlines every ``period``.

    Measured like the simulator's realtime jitter (|period - T| between
    consecutive wake-ups), without ROS: what a 100 Hz loop gets on this
    machine at all.
    """
    n = max(2, int(round(seconds / period)))
    t0 = time.monotonic()
    last = t0
    periods = []
    for k in range(1, n + 1):
        delay = t0 + k * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        now = time.monotonic()
        periods.append(now - last)
        last = now
    jitter = np.abs(np.array(periods) - period)
    return {"period": period, "wakeups": n, "jitter_p50": float(np.median(jitter)),
            "jitter_p99": float(np.percentile(jitter, 99)), "jitter_max": float(jitter.max()),
            "late_wakeups": int(np.sum(np.array(periods) > 1.5 * period))}


# -- everything ------------------------------------------------------------------
def run_all(scale: float = 1.0, skip_realtime: bool = False, domain_base: int | None = None,
            progress=print) -> dict:
    """Every measurement at ``scale`` (see :func:`sizes`), in a fixed order, one at a time."""
    import pinocchio as pin

    s = sizes(scale)
    domains = pick_domains(14, domain_base)
    res: dict = {"scale": scale, "sizes": s,
                 "machine": {"cpus": os.cpu_count(), "nproc": len(os.sched_getaffinity(0)), "python": platform.python_version(),
                             "pinocchio": pin.__version__, "numpy": np.__version__,
                             "rmw": os.environ.get("RMW_IMPLEMENTATION", "default (Fast DDS)"),
                             "loadavg_start": list(os.getloadavg()), "cpu_times_start": cpu_times()}}
    progress(f"in-process closed loop ({s['inprocess_seconds']:.2f} s) ...")
    loop = inprocess_loop(s["inprocess_seconds"])
    log = loop.pop("_log")
    inputs = trajectory_inputs(log)
    progress("floor: bare pin.aba calls, integrator alone, naive RK4 ...")
    floor = aba_floor(inputs, loop["substeps"], s["floor_seconds"])
    integ = integrator_only(inputs, loop["substeps"], loop["integration_step"], s["floor_seconds"])
    naive = naive_rk4(inputs, loop["substeps"], loop["integration_step"], s["naive_seconds"])
    loop["floor_ratio_apart"] = loop["us_per_step"] / floor["us_per_step"]
    for r in (integ, naive):
        r["floor_ratio_cpu"] = r["cpu_us_per_step"] / floor["cpu_us_per_step"]
    integ["floor_ratio"] = integ["us_per_step"] / floor["us_per_step"]
    naive["floor_ratio"] = naive["us_per_step"] / floor["us_per_step"]
    res.update(in_process=loop, aba_floor=floor, integrator_only=integ, naive_rk4=naive)
    progress("the plant's RK4 step beside MuJoCo's (bench_peer) ...")
    try:
        res["mujoco_peer"] = bench_peer.rk4_peer(inputs, loop["integration_step"], s["peer_seconds"], loop["substeps"])
    except ImportError:   # a bench-only extra: the test suite's venv runs the rest without it
        res["mujoco_peer"] = {"error": "mujoco is not installed (pip install -r requirements-bench.txt)"}
    progress(f"in-process closed loop with three MRAC joints ({s['inprocess_seconds']:.2f} s) ...")
    mrac = inprocess_loop(s["inprocess_seconds"], controller="mrac2")
    mrac.pop("_log")
    res["in_process_mrac"] = mrac
    progress("dynamical network (Sec. 4.2): equilibrium iterations and evaluation time ...")
    res["dynamical_network"] = dynamical_network()
    progress(f"in-process closed loop with three dnn joints ({s['inprocess_seconds']:.2f} s) ...")
    dnn = inprocess_loop(s["inprocess_seconds"], controller="dnn")
    dnn.pop("_log")
    res["in_process_dnn"] = dnn
    progress("dnn equilibrium iterations per solve (one run) ...")
    res["dnn_iterations"] = dnn_equilibrium_iterations()
    progress(f"arm_train_dnn ({s['train_dnn_passes']} passes) ...")
    res["train_dnn"] = train_dnn_time(s["train_dnn_passes"])
    for key, over in (("in_process_vsc", None), ("in_process_vsc_nn", VSC_NN),
                      ("in_process_vsc_all_nn", {**VSC_NN, "source": "nn"})):
        progress(f"in-process closed loop with three vsc joints {over or ''} ({s['inprocess_seconds']:.2f} s) ...")
        r = inprocess_loop(s["inprocess_seconds"], controller="vsc", overrides=over)
        r.pop("_log")
        res[key] = r
    progress(f"whole in-process runs, set-up included ({s['whole_runs']} + 1 of each) ...")
    res["whole_runs"] = bench_goals.whole_runs(s["whole_runs"], floor=bench_paired.timed(
        bare_aba_pass(inputs, 4 * loop["substeps"])), floor_steps=len(inputs))
    progress(f"controller update times ({s['controller_steps']} samples each) ...")
    res["controllers"] = controller_update_times(s["controller_steps"])
    for label, over in VSC_VARIANTS.items():
        res["controllers"][label] = controller_update_times(s["controller_steps"], names=["vsc"],
                                                            overrides=over)["vsc"]
    progress("NN_p training (arm_runtime.train_vsc) ...")
    res["vsc_training"] = vsc_training_time(scale)
    progress(f"ping-pong ({s['pingpong_exchanges']} round trips, domain {domains[0]}) ...")
    res["ping_pong"] = ping_pong(domains[0], s["pingpong_exchanges"], s["pingpong_warmup"])
    if events_executor_available():
        progress(f"ping-pong on the EventsExecutor (domain {domains[4]}) ...")
        res["ping_pong_events"] = ping_pong(domains[4], s["pingpong_exchanges"], s["pingpong_warmup"],
                                            executor="events")
    progress(f"per-sample message costs ({s['message_repeats']} each, domain {domains[7]}) ...")
    res["messages"] = bench_messages.message_costs(domains[7], s["message_repeats"], s["message_warmup"])
    res.update(graph_rows(s, domains[0], (domains[1], domains[8], domains[2], domains[5], domains[6]),
                          domains[9:14], progress))
    if not skip_realtime:
        progress(f"timer floor: a bare 100 Hz sleep loop ({s['sleep_jitter_duration']} s) ...")
        res["sleep_jitter"] = sleep_jitter(s["sleep_jitter_duration"])
        progress(f"realtime ({s['realtime_duration']} s of {SCENARIO} at 100 Hz, domain {domains[3]}) ...")
        res["realtime"] = graph_run(domains[3], "realtime", False, s["realtime_duration"])
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    res["machine"]["steal_share"] = steal_share(res["machine"]["cpu_times_start"], cpu_times())
    return res


def _goal(ok: bool) -> str:
    return "yes" if ok else "**no**"


def _host_note(row: dict) -> str:
    """An in-process row's loop against the bare ABA floor timed by turns with it (:func:`inprocess_loop`):
    how fast the host ran while the row was measured."""
    if "floor_ratio" not in row:
        return ""
    return (f"; {row['floor_ratio']:.2f}x its bare-ABA floor timed by turns with it "
            f"({row['floor_us_per_step']:.1f} us/step)")


def dnn_rows(res: dict) -> list[tuple[str, str, str]]:
    """The rows of the dnn measurements (those present in ``res``)."""
    rows = []
    dn = res.get("in_process_dnn")
    if dn:
        rows.append(("in-process loop with three dnn joints, multiple of real time",
                     f"{dn['realtime_factor']:.1f}x",
                     f">= {GOAL_REALTIME_FACTOR:.0f}x: {_goal(dn['realtime_factor'] >= GOAL_REALTIME_FACTOR)}; "
                     f"{dn['us_per_step']:.1f} us/step" + _host_note(dn)))
    di = res.get("dnn_iterations")
    if di:
        rows.append(("dnn equilibrium iterations per solve", f"median {di['median']:g}, p99 {di['p99']:g}",
                     f"max {di['max']}; {di['solves']} solves of NN_phi and NN_psi on {di['scenario']}, "
                     f"{di['failures']} not converged"))
    td = res.get("train_dnn")
    if td:
        rows.append(("arm_train_dnn, whole regeneration", f"{td['seconds']:.1f} s",
                     f"{td['passes']} passes of each net kind; CPU {td['cpu_seconds']:.1f} s"))
    return rows


def _rounds_note(row: dict) -> str:
    """Which of :func:`graph_rows`' rounds the row is, and every round's rate."""
    rounds = row.get("rounds") or []
    if len(rounds) < 2:
        return ""
    rates = ", ".join(f"{r['steps_per_second']:.0f}" for r in rounds)
    return f"; the round with the median {row['median_of'].replace('_', ' ')} of {len(rounds)} (steps/s: {rates})"


def markdown(res: dict) -> str:
    """The results as markdown tables: issue 25's goal rows, then every measurement (value, goal / floor),
    the per-sample messages and the controllers' update times."""
    rows = []
    lp, fl, ig, nv = res["in_process"], res["aba_floor"], res["integrator_only"], res["naive_rk4"]
    rows.append(("in-process loop, multiple of real time", f"{lp['realtime_factor']:.1f}x",
                 f">= {GOAL_REALTIME_FACTOR:.0f}x: {_goal(lp['realtime_factor'] >= GOAL_REALTIME_FACTOR)}"))
    mr = res.get("in_process_mrac")
    if mr:
        rows.append(("in-process loop with three MRAC joints (mrac2), multiple of real time",
                     f"{mr['realtime_factor']:.1f}x",
                     f">= {GOAL_REALTIME_FACTOR:.0f}x: {_goal(mr['realtime_factor'] >= GOAL_REALTIME_FACTOR)}; "
                     f"{mr['us_per_step']:.1f} us/step" + _host_note(mr)))
    rows += dnn_rows(res)
    for key, label in (("in_process_vsc", "in-process loop with three vsc joints (bundled: line, p = 5, c = 1)"),
                       ("in_process_vsc_nn", "in-process loop with three vsc joints (adaptive, NN_p)"),
                       ("in_process_vsc_all_nn", "in-process loop with three vsc joints (adaptive, NN_a/NN_b + NN_p)")):
        vr = res.get(key)
        if vr:
            cpu_factor = 1e6 * vr["substeps"] * vr["integration_step"] / vr["cpu_us_per_step"]
            rows.append((label, f"{vr['realtime_factor']:.1f}x",
                         f">= {GOAL_REALTIME_FACTOR:.0f}x: {_goal(vr['realtime_factor'] >= GOAL_REALTIME_FACTOR)}; "
                         f"{vr['us_per_step']:.1f} us/step; by CPU time {cpu_factor:.1f}x "
                         f"({vr['cpu_us_per_step']:.1f} us/step)" + _host_note(vr)))
    rows.append(("in-process loop, time per control step", f"{lp['us_per_step']:.1f} us",
                 f"median of {lp['runs']} runs of {lp['scenario']} ({lp['steps']} steps); "
                 f"best run {lp['us_per_step_min']:.1f} us; by turns with its floor passes"))
    rows.append(("floor: bare pin.aba", f"{fl['us_per_aba']:.3f} us/call x {fl['aba_per_step']} "
                 f"= {fl['us_per_step']:.1f} us/step", "4 ABA x substeps per control period, in a hot loop of "
                 f"its own; by turns with the loop's runs: {lp['floor_us_per_step']:.1f} us/step"))
    rows.append(("in-process loop / floor", f"{lp['floor_ratio']:.2f}x",
                 f"<= {GOAL_FLOOR_RATIO}x: {_goal(lp['floor_ratio'] <= GOAL_FLOOR_RATIO)}; runs and floor passes by "
                 f"turns, the median of {lp['floor_pairs']} pairs' ratios (by CPU time {lp['floor_ratio_cpu']:.2f}x; "
                 f"best run vs best pass {lp['floor_ratio_min']:.2f}x; the two rows above, timed apart: "
                 f"{lp['floor_ratio_apart']:.2f}x)"))
    rows.append(("integrator (rk4_hold) alone / floor", f"{ig['floor_ratio']:.2f}x",
                 f"{ig['us_per_step']:.1f} us/step; by CPU time {ig['floor_ratio_cpu']:.2f}x"))
    rows.append(("naive f(t, x) RK4 / floor", f"{nv['floor_ratio']:.2f}x",
                 f"{nv['us_per_step']:.1f} us/step; by CPU time {nv['floor_ratio_cpu']:.2f}x"))
    pe = res.get("mujoco_peer")
    if pe and "error" not in pe:
        ag = pe["agreement"]
        rows.append((f"plant RK4 step (rk4_hold, {pe['substeps']} substeps a call, as the plant steps) / MuJoCo "
                     f"{pe['mujoco']} mj_step (RK4, same URDF, nstep={pe['substeps']})",
                     f"{pe['ratio']:.2f}x", f"{pe['plant_us_per_rk4_step']:.1f} vs {pe['mujoco_us_per_rk4_step']:.1f} "
                     f"us per RK4 step of {pe['integration_step']} s (bare ABA x 4: {pe['aba_us_per_rk4_step']:.1f} us); "
                     f"same dynamics: qacc differs by at most {ag['qacc_max_abs_diff']:.1e} "
                     f"(relative {ag['qacc_max_rel_diff']:.1e}), one step's state by {ag['rk4_step_max_abs_diff']:.1e}, "
                     f"{ag['substeps']} steps' by {ag['period_max_abs_diff']:.1e}, on {ag['states']} states"))
        rows.append(("plant RK4 step / MuJoCo mj_step, one step a call", f"{pe['ratio_one_step']:.2f}x",
                     f"{pe['plant_us_one_step']:.1f} vs {pe['mujoco_us_one_step']:.1f} us (each call's own cost on "
                     "one step; the plant makes one call a control period)"))
    dn = res.get("dynamical_network")
    if dn:
        rows.append(("dynamical network (Sec. 4.2), equilibrium iterations per solve",
                     f"median {dn['iterations_median']:.0f}, p99 {dn['iterations_p99']:.0f}",
                     f"max {dn['iterations_max']}, {dn['failures']} failed of {dn['solves']} (Example 4.4 "
                     f"identification, LMS on); {dn['us_per_eval']:.1f} us per evaluation, "
                     f"{dn['us_per_lms_step']:.1f} us per LMS step"))
    for key, label in (("ping_pong", "rclpy ping-pong, 2 processes (SingleThreadedExecutor, as each goal row's own)"),
                       ("ping_pong_events", "rclpy ping-pong, 2 processes (EventsExecutor, as the nodes)")):
        pp = res.get(key)
        if pp:
            rows.append((label, f"{pp['round_trips_per_second']:.0f} round trips/s",
                         f"{pp['us_per_round_trip']:.0f} us each, p99 {pp['latency_p99_us']:.0f} us, "
                         f"{pp['exchanges']} exchanges"))
    for key, label in (("lockstep", "lockstep graph, multi-process"),
                       ("lockstep_recorded", "lockstep graph, multi-process, recording a bag"),
                       ("lockstep_composed", "lockstep graph, composed")):
        r = res.get(key)
        if r:
            rows.append((label, f"{r['steps_per_second']:.0f} steps/s",
                         f"{r['pingpong_ratio']:.3f} x the ping-pong rate just before it "
                         f"({r['round_trips_per_second']:.0f}/s); {r['steps']} steps in {r['wall_time']:.2f} s"
                         + _rounds_note(r)))
    for key, label in (("lockstep_mrac", "lockstep graph, three MRAC joints"),
                       ("lockstep_supervised", "lockstep graph, three MRAC joints + rule supervisor")):
        r = res.get(key)
        if r:
            note = f"{r['steps']} steps in {r['wall_time']:.2f} s" + _rounds_note(r)
            if "unsupervised_ratio" in r:
                note = f"{r['unsupervised_ratio']:.2f} x the graph without the supervisor just before it; " + note
            rows.append((label, f"{r['steps_per_second']:.0f} steps/s", note))
    sup = res.get("lockstep_supervised") or {}
    if "traffic_floor_ratios" in sup:
        ratios = sup["traffic_floor_ratios"]
        rows.append(("the wire's floor of each way to supervise (`bench_floor --supervised --traffic`), "
                     "against the MRAC graph's floor",
                     ", ".join(f"{t} {x:.2f}" for t, x in ratios.items()),
                     f"each the median of {len(sup['rounds'])} rounds' ratios, in the supervised row's window; "
                     + "; ".join(f"{t}: {why}" for t, why in bench_floor.SUPERVISED_TRAFFIC.items())))
    for key in ("lockstep", "lockstep_recorded", "lockstep_composed", "lockstep_mrac", "lockstep_supervised"):
        r = res.get(key)
        if r and "floor" in r:
            f = r["floor"]
            rows.append((f"the wire's floor under `{key}`: its messages between bare rclpy nodes",
                         f"{f['steps_per_second']:.0f} steps/s",
                         f"the floor is {r['floor_share']:.0%} of the row's time per step "
                         f"({1e6 / f['steps_per_second']:.0f} of {1e6 / r['steps_per_second']:.0f} us); "
                         f"{f['steps']} steps, {f['executor']}"))
    vt = res.get("vsc_training")
    if vt:
        from arm_runtime.train_vsc import GENERAL_EPOCHS, ID_PASSES, SPECIALIZED_PASSES

        rows.append(("NN_a, NN_b training (identification, `train_vsc`)", f"{vt['id_s']:.1f} s",
                     f"3 joints, {vt['id_passes']} LMS passes over 400 samples (the bundled weights: {ID_PASSES})"))
        rows.append(("NN_p training (general + specialized, `train_vsc`)", f"{vt['total_s']:.1f} s",
                     f"general data and learning {vt['general_s']:.1f} s; {vt['general_epochs']} epochs, "
                     f"{vt['passes']} passes (the bundled weights: {GENERAL_EPOCHS} and {SPECIALIZED_PASSES})"))
    rt = res.get("realtime")
    if rt:
        rows.append(("realtime 100 Hz, deadline misses", f"{rt['deadline_misses']}",
                     f"0: {_goal(rt['deadline_misses'] == 0)}; {rt['steps']} steps"))
        rows.append(("realtime 100 Hz, period jitter p99", f"{rt['period_jitter_p99'] * 1e3:.3f} ms",
                     f"max {rt['period_jitter_max'] * 1e3:.3f} ms"))
    sj = res.get("sleep_jitter")
    if sj:
        rows.append(("timer floor: bare 100 Hz sleep loop, jitter p99", f"{sj['jitter_p99'] * 1e3:.3f} ms",
                     f"max {sj['jitter_max'] * 1e3:.3f} ms; {sj['late_wakeups']} of {sj['wakeups']} wake-ups "
                     f"> 1.5 T late (no ROS: the machine itself)"))
    out = [bench_goals.markdown(res), "", "| measurement | value | goal / notes |", "| --- | --- | --- |"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    m = res.get("machine", {})
    if "loadavg_start" in m:
        rows_note = f"{m.get('cpus')} CPUs; load average (1 min) {m['loadavg_start'][0]:.2f} at the start"
        if "loadavg_end" in m:
            rows_note += f", {m['loadavg_end'][0]:.2f} at the end"
        if m.get("steal_share") is not None:
            rows_note += f"; steal {100 * m['steal_share']:.1f} % of the CPUs' time during the bench (/proc/stat)"
        out.append(f"| machine | {rows_note} | numbers are noisy when the load exceeds the CPU count, and when the "
                   "hypervisor steals time (a load the load average does not show) |")
    out += ["", "| controller | controllers x joints | us per step() | us per joint | us per sample |",
            "| --- | --- | --- | --- | --- |"]
    for name, c in res.get("controllers", {}).items():
        if "error" in c:
            out.append(f"| {name} | - | error: {c['error']} | - | - |")
        else:
            out.append(f"| {name} | {c['controllers']} x {c['joints_per_controller']} | {c['us_per_call']:.1f} "
                       f"(median {c['us_per_call_median']:.1f}) | {c['us_per_joint']:.1f} | {c['us_per_sample']:.1f} |")
    if res.get("messages"):
        out += ["", bench_messages.markdown(res["messages"])]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every size / 6: realtime 10 s instead of 60 s")
    ap.add_argument("--skip-realtime", action="store_true", help="leave out the realtime run")
    ap.add_argument("--out", default=None, help="also write the results as JSON here")
    ap.add_argument("--domain-base", type=int, default=None,
                    help="use ROS_DOMAIN_ID base..base+8 (default: drawn from 215..232)")
    ap.add_argument("--scale", type=float, default=None, help=argparse.SUPPRESS)   # tests: tiny sizes
    # The ping-pong's processes (internal).
    ap.add_argument("--role", choices=("ping", "pong"), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--exchanges", type=int, default=2000, help=argparse.SUPPRESS)
    ap.add_argument("--warmup", type=int, default=200, help=argparse.SUPPRESS)
    ap.add_argument("--timeout", type=float, default=120.0, help=argparse.SUPPRESS)
    ap.add_argument("--executor", choices=("single", "events"), default="single", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role:
        return _pingpong_role(args.role, args.exchanges, args.warmup, args.timeout, args.executor)
    if args.domain_base is not None and not 0 <= args.domain_base <= 224:
        ap.error("--domain-base must be in 0..224")
    scale = args.scale if args.scale is not None else (1.0 / 6.0 if args.quick else 1.0)
    if not scale > 0:
        ap.error("--scale must be positive")
    res = run_all(scale, args.skip_realtime, args.domain_base, progress=lambda m: print(m, file=sys.stderr, flush=True))
    table = markdown(res)
    print(table)
    if args.out:
        res["table"] = table
        Path(args.out).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
