"""The cost of each per-sample message the graph sends: publish plus take, in one process and across two.

The messages are the graph's own, filled as its nodes fill them, from sample
100 of an in-process run of the composite task under mrac2
(:func:`sample_messages`): the simulator's ``/clock``, ``/reference`` (two
trajectory points), ``/arm_status/values`` (sample, power, load as a
Float64MultiArray, :func:`encode_sample`) and ``/joint_states``, and one
controller's ``/joint_commands`` and ``/<node>/status/values`` (the sample, the
command and the law's diagnostics record as a Float64MultiArray,
:func:`status_values_msg`). The simulator's ``/arm_status`` text (its counters)
and each controller's ``/<node>/status`` text go out on change and once a second
of simulated time, not per sample: they are not in the table.

For each: its wire size (serialized CDR, as the nodes write it: :mod:`arm_interfaces.cdr`);
the Python (de)serialization alone; ``one_process``: one node publishes and its
own subscription takes the message on the same executor (rclpy has no
intra-process delivery: this goes through the DDS); ``two_processes``: a
round trip with an echo process that publishes every message it takes back
unchanged, halved (one publish plus one take across processes). The graph's
QoS (reliable, volatile, depth 1000); the SingleThreadedExecutor of the bench's reference ping-pong
(the nodes spin rclpy's EventsExecutor, whose per-message cost is lower).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

RESULT_PREFIX = "BENCH_MESSAGES "


def sample_messages(k: int = 100, controller: str = "mrac2") -> dict:
    """topic label -> message, as the graph fills them at sample ``k`` of composite under ``controller``."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory

    from arm_interfaces.cdr import read_float64_array
    from arm_interfaces.messages import encode_sample, joint_state, status_values_msg
    from arm_runtime.engine import build_controllers
    from stanford_arm_sim.dh import ARM_JOINTS
    from stanford_arm_sim.plant import ArmSimulation, PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    config = PlantConfig()
    names = list(ARM_JOINTS)
    sim = ArmSimulation(load_scenario("composite"), config)
    controllers = build_controllers(controller, names, config.control_period)
    obs = sim.observe()
    for c in controllers:
        c.reset(obs)
    u = np.zeros(3)
    for _ in range(k):
        obs = sim.observe()
        outs = [c.step(obs) for c in controllers]
        for c, out in zip(controllers, outs):
            u[list(c.joints)] = out.effort
        sim.advance(u)
    obs = sim.observe()
    out = controllers[0].step(obs)
    period_ns = int(round(config.control_period * 1e9))
    _, ref, values, clock = encode_sample(names, obs, period_ns)
    # The nodes write every one serialized (arm_interfaces.cdr); here as the messages they are.
    ref, clock = deserialize_message(ref, JointTrajectory), deserialize_message(clock, Clock)
    t_ns = obs.k * period_ns
    js = joint_state(names, t_ns, obs.position, obs.velocity, obs.effort)
    numbers = Float64MultiArray(data=read_float64_array(values).data)
    return {"/clock (rosgraph_msgs/Clock)": clock,
            "/reference (trajectory_msgs/JointTrajectory, 2 points)": ref,
            "/arm_status/values (std_msgs/Float64MultiArray)": numbers,
            "/joint_states (sensor_msgs/JointState)": js,
            "/joint_commands (sensor_msgs/JointState, one joint)": joint_state(names[:1], t_ns, [], [], out.effort),
            "controller values (std_msgs/Float64MultiArray)": status_values_msg(obs.k, out.effort.tolist(),
                                                                                 out.diagnostics.to_numbers())}


def _topic(i: int, side: str) -> str:
    return f"/bench/msg{i}/{side}"


def _qos():
    from arm_interfaces import topics
    from arm_interfaces.ros_qos import qos_profile

    return qos_profile(topics.DATA_QOS)


def _median_us(f, repeats: int) -> float:
    t = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        f()
        t[i] = time.perf_counter() - t0
    return float(np.median(t)) * 1e6


def serialization(messages: dict, repeats: int = 200) -> dict:
    """Wire size (as the nodes write it) and the median time of ``serialize_message`` and
    ``deserialize_message`` of each message, and of the nodes' own writer (arm_interfaces.cdr),
    which they publish every one with (``nodes_write_us``), and for what they take (a JointState,
    a Float64MultiArray) their own reader (``nodes_read_us``)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory

    from arm_interfaces.cdr import (Float64ArrayWriter, JointStateReader, JointStateWriter, ReferenceWriter,
                                    read_float64_array, write_clock)

    out = {}
    for label, msg in messages.items():
        wire = serialize_message(msg)
        out[label] = {"type": f"{type(msg).__module__.split('.')[0]}/{type(msg).__name__}", "wire_bytes": len(wire),
                      "serialize_us": _median_us(lambda: serialize_message(msg), repeats),
                      "deserialize_us": _median_us(lambda: deserialize_message(wire, type(msg)), repeats)}
        if isinstance(msg, JointState):
            layout = (msg.name, len(msg.position), len(msg.velocity), len(msg.effort))
            writer, read = JointStateWriter(*layout), JointStateReader([layout]).read
            arrays = [list(a) for a in (msg.position, msg.velocity, msg.effort) if len(a)]
            t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            write = lambda: writer.write(t_ns, *arrays)  # noqa: E731
        elif isinstance(msg, Float64MultiArray):
            numbers, writer, read = list(msg.data), Float64ArrayWriter(len(msg.data)), read_float64_array
            write = lambda: writer.write(numbers)  # noqa: E731
        elif isinstance(msg, JointTrajectory):
            period_ns = _nanoseconds(msg.points[1].time_from_start) if len(msg.points) > 1 else 0
            writer, read = ReferenceWriter(msg.joint_names, len(msg.points), period_ns), None
            arrays = [list(getattr(pt, a)) for pt in msg.points for a in ("positions", "velocities", "accelerations")]
            t_ns = _nanoseconds(msg.header.stamp)
            write = lambda: writer.write(t_ns, *arrays)  # noqa: E731
        elif isinstance(msg, Clock):
            t_ns, read = _nanoseconds(msg.clock), None
            write = lambda: write_clock(t_ns)  # noqa: E731
        else:
            continue
        written = write()
        if deserialize_message(written, type(msg)) != msg:
            raise RuntimeError(f"the nodes' writer of {label} wrote another message")
        out[label].update(wire_bytes=len(written), nodes_write_us=_median_us(write, repeats))
        if read is not None:
            out[label]["nodes_read_us"] = _median_us(lambda: read(written), repeats)
    return out


def _nanoseconds(t) -> int:
    return t.sec * 10**9 + t.nanosec


def _spin_until(executor, flag: dict, key, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while flag.get(key) is None:
        if time.monotonic() > deadline:
            raise RuntimeError(f"no message within {timeout} s")
        executor.spin_once(timeout_sec=0.05)


def one_process(messages: dict, repeats: int = 300, warmup: int = 30) -> dict:
    """Per message: median and p99 of publish plus its take by a subscription of the same node and executor."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_messages_one")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    out = {}
    try:
        for i, (label, msg) in enumerate(messages.items()):
            got: dict = {}
            pub = node.create_publisher(type(msg), _topic(i, "one"), _qos())
            sub = node.create_subscription(type(msg), _topic(i, "one"), lambda m, g=got: g.__setitem__("m", m),
                                           _qos())
            deadline = time.monotonic() + 10.0
            while pub.get_subscription_count() < 1:
                if time.monotonic() > deadline:
                    raise RuntimeError("the subscription never matched")
                executor.spin_once(timeout_sec=0.02)
            times = np.empty(repeats)
            for r in range(warmup + repeats):
                got.clear()
                t0 = time.perf_counter()
                pub.publish(msg)
                _spin_until(executor, got, "m", 5.0)
                if r >= warmup:
                    times[r - warmup] = time.perf_counter() - t0
            out[label] = {"us": float(np.median(times)) * 1e6, "p99_us": float(np.percentile(times, 99)) * 1e6,
                          "repeats": repeats}
            node.destroy_subscription(sub)
            node.destroy_publisher(pub)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return out


def _echo(count: int, timeout: float) -> int:
    """The echo process: every message taken on ``/bench/msgI/ping`` published back on ``.../pong``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from arm_interfaces.node_runtime import StopFlag

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    stop.install()
    node = rclpy.create_node("bench_messages_echo")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    messages = sample_messages()
    for i, msg in enumerate(messages.values()):
        pub = node.create_publisher(type(msg), _topic(i, "pong"), _qos())
        node.create_subscription(type(msg), _topic(i, "ping"), pub.publish, _qos())
    deadline = time.monotonic() + timeout
    try:
        while not stop and rclpy.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def _env(domain_id: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT (the nodes' clean shutdown), then SIGKILL after ``timeout`` seconds."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def pair_result(partner: list, ping: list, env: dict, timeout: float, prefix: str, what: str) -> dict:
    """Run ``ping`` against a ``partner`` process started first (both commands, on ``env``); stop the
    partner; the JSON of ping's last line starting with ``prefix`` (``what`` names a failure)."""
    other = subprocess.Popen(partner, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        done = subprocess.run(ping, env=env, capture_output=True, text=True, timeout=timeout + 30)
    finally:
        stop(other)
        other.communicate()
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(prefix)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"{what} failed (exit {done.returncode}): {done.stdout[-2000:]}{done.stderr[-2000:]}")
    return json.loads(lines[-1][len(prefix):])


def two_processes(messages: dict, domain_id: int, repeats: int = 300, warmup: int = 30,
                  timeout: float = 120.0) -> dict:
    """Per message: half the median round trip through an echo process on ``domain_id``."""
    base = [sys.executable, "-m", "arm_graph.bench_messages", "--timeout", str(timeout), "--role"]
    return pair_result(base + ["echo"], base + ["ping", "--repeats", str(repeats), "--warmup", str(warmup)],
                       _env(domain_id), timeout, RESULT_PREFIX, "message round trips")


def _ping(repeats: int, warmup: int, timeout: float) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_messages_ping")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    out = {}
    code = 0
    try:
        for i, (label, msg) in enumerate(sample_messages().items()):
            got: dict = {}
            pub = node.create_publisher(type(msg), _topic(i, "ping"), _qos())
            sub = node.create_subscription(type(msg), _topic(i, "pong"), lambda m, g=got: g.__setitem__("m", m),
                                           _qos())
            deadline = time.monotonic() + timeout
            while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
                if time.monotonic() > deadline:
                    raise RuntimeError("the echo never matched")
                executor.spin_once(timeout_sec=0.02)
            times = np.empty(repeats)
            r = 0
            while r < warmup + repeats:
                got.clear()
                t0 = time.perf_counter()
                pub.publish(msg)
                try:
                    _spin_until(executor, got, "m", 1.0)
                except RuntimeError:
                    continue   # sent before the echo's own publisher had matched us: send it again
                if r >= warmup:
                    times[r - warmup] = time.perf_counter() - t0
                r += 1
            out[label] = {"us": float(np.median(times)) / 2 * 1e6, "p99_us": float(np.percentile(times, 99)) / 2 * 1e6,
                          "repeats": repeats}
        print(RESULT_PREFIX + json.dumps(out), flush=True)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        code = 1
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return code


def message_costs(domain_id: int, repeats: int = 300, warmup: int = 30) -> dict:
    """Every measurement of this module, per message: wire size, (de)serialization, one process, two."""
    messages = sample_messages()
    ser = serialization(messages)
    one = one_process(messages, repeats, warmup)
    two = two_processes(messages, domain_id, repeats, warmup)
    return {label: {**ser[label], "one_process_us": one[label]["us"], "one_process_p99_us": one[label]["p99_us"],
                    "two_processes_us": two[label]["us"], "two_processes_p99_us": two[label]["p99_us"],
                    "repeats": repeats} for label in messages}


def markdown(costs: dict) -> str:
    out = ["| message | wire bytes (CDR) | serialize / deserialize (us) | the nodes' own write / read (us) | "
           "publish + take, one process (us) | publish + take, two processes (us, half a round trip) |",
           "| --- | --- | --- | --- | --- | --- |"]
    for label, c in costs.items():
        own = "-" if "nodes_write_us" not in c else \
            f"{c['nodes_write_us']:.1f} / " + (f"{c['nodes_read_us']:.1f}" if "nodes_read_us" in c else "-")
        out.append(f"| {label} | {c['wire_bytes']} | {c['serialize_us']:.1f} / {c['deserialize_us']:.1f} | {own} | "
                   f"{c['one_process_us']:.0f} (p99 {c['one_process_p99_us']:.0f}) | "
                   f"{c['two_processes_us']:.0f} (p99 {c['two_processes_p99_us']:.0f}) |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_messages", description=__doc__.splitlines()[0])
    ap.add_argument("--domain-id", type=int, default=232, help="the two-process round trips' ROS_DOMAIN_ID")
    ap.add_argument("--repeats", type=int, default=300, help="timed exchanges per message")
    ap.add_argument("--warmup", type=int, default=30, help="untimed exchanges per message first")
    ap.add_argument("--timeout", type=float, default=120.0, help=argparse.SUPPRESS)
    ap.add_argument("--role", choices=("echo", "ping"), default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.warmup < 0:
        ap.error("--repeats must be at least 1 and --warmup at least 0")
    if not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    if args.role == "echo":
        return _echo(args.repeats, args.timeout)
    if args.role == "ping":
        return _ping(args.repeats, args.warmup, args.timeout)
    try:
        costs = message_costs(args.domain_id, args.repeats, args.warmup)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(markdown(costs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
