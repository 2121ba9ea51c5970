"""``python -m arm_graph.bench_node_step``: each node's own work per sample, alone, without the wire (bench-only).

The lockstep rows' time per step is the wire's (arm_graph.bench_floor) plus the
nodes' own work. This measures the latter where nothing else runs: one node in
this process, its subscriptions' callbacks called directly with the serialized
messages it would take, its publishers stubbed (no DDS traffic; what is not
serialized yet is serialized, as rclpy's ``publish`` does), the thread's CPU
time of those calls per sample, the best of ``--passes`` passes of ``--samples``
samples of composite:

- ``arm_sim``: three commands in (the efforts an in-process pid run sent), the
  plant's step, sample k+1 out (``ArmSimNode._on_command``);
- a controller (``pid`` and ``mrac2``): the state in, the law's step, the command
  and the values out (``JointControllerNode._on_state``);
- the ``supervisor`` (rules, over three ``mrac2`` controllers' values): the
  simulator's values and the three controllers' values in (and the state, were a
  unit it can run to read it), the decisions and the signal out (a variant
  request is answered at once);
- the ``bag_recorder`` on simulated time: the ten messages of a recorded pid
  graph's sample in, and its share of the batch written to the MCAP file.

Each is timed twice: **warm**, the messages one after another as in any loop,
and **cold**, with the caches evicted before each message (``--evict-mib`` of
memory written, twice the last-level cache of the bench machine by default). In
the running graph each message arrives after the other processes and their DDS
threads have had the cores, so a node's work there sits between the two; the
cold column is what it costs when none of its code or data is still cached.

Set beside a row's time per step and its floor, this says how much of the row is
the nodes' work, and so how much four processes sharing two cores add.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from types import SimpleNamespace

PERIOD_NS = 10_000_000
# Written before each message in the cold column: twice the 32 MiB L3 of the bench machine.
EVICT_MIB = 64


def _efforts_and_states(samples: int):
    """The composite task's first ``samples`` samples under in-process pid: each sample's efforts
    and its state as the simulator writes it."""
    import numpy as np

    from arm_interfaces.messages import SampleEncoder
    from arm_runtime.engine import build_controllers
    from stanford_arm_sim.dh import ARM_JOINTS
    from stanford_arm_sim.plant import ArmSimulation, PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    scenario = load_scenario("composite")
    sim = ArmSimulation(dataclasses.replace(scenario, duration=max(scenario.duration, samples * 0.01 + 1)),
                        PlantConfig())
    encoder = SampleEncoder(ARM_JOINTS, PERIOD_NS)
    controllers = build_controllers("pid", list(ARM_JOINTS), 0.01)
    obs = sim.observe()
    for c in controllers:
        c.reset(obs)
    efforts, states = [], []
    for _ in range(samples):
        obs = sim.observe()
        states.append(encoder.state_of(obs))
        u = np.zeros(len(ARM_JOINTS))
        for c in controllers:
            u[list(c.joints)] = c.step(obs).effort
        efforts.append(u.tolist())
        sim.advance(u)
    return sim, efforts, states


def _stub(sink: list | None, *publishers) -> None:
    """Publishers that send nothing, but serialize what they are given as rclpy's ``publish`` does;
    with ``sink``, each sample's messages kept as (topic, bytes)."""
    from rclpy.serialization import serialize_message

    for p in publishers:
        if sink is None:
            # What rclpy's publish does before the DDS: serialize what is not serialized yet.
            p.publish = lambda msg: None if isinstance(msg, bytes) else serialize_message(msg)
        else:
            p.publish = lambda msg, topic=p.topic_name: sink.append(
                (topic, msg if isinstance(msg, bytes) else serialize_message(msg)))
        p.get_subscription_count = lambda: 1    # as if recorded: every per-sample message is filled


class _Evictor:
    """Writes ``mib`` MiB of memory, so that what a sample finds in the caches is nothing of its own."""

    def __init__(self, mib: int):
        import numpy as np

        self._np = np
        self._junk = np.zeros(mib * 2 ** 20 // 8)

    def __call__(self) -> None:
        self._np.add(self._junk, 1.0, out=self._junk)


class _Takes:
    """Hands a node one message: its callback called with it, the thread's CPU time of that call alone
    added up; cold, after the caches were evicted (``evict``)."""

    def __init__(self, evict=None):
        self.evict, self.ns = evict, 0

    def __call__(self, callback, data) -> None:
        if self.evict is not None:
            self.evict()
        t0 = time.thread_time_ns()
        callback(data)
        self.ns += time.thread_time_ns() - t0


def _best(run_sample, reset, passes: int, samples: int, evict=None, tail=None) -> float:
    """us of thread CPU per sample, the best of ``passes``: ``run_sample(k, takes)`` for each sample
    (each of its messages handed over by ``takes``: :class:`_Takes`), plus ``tail()`` (work a node
    does once for all of them), per sample."""
    best = float("inf")
    for _ in range(passes):
        reset()
        takes = _Takes(evict)
        for k in range(samples):
            run_sample(k, takes)
        if tail is not None:
            t0 = time.thread_time_ns()
            tail()
            takes.ns += time.thread_time_ns() - t0
        best = min(best, takes.ns / samples)
    return best / 1e3


def measure(samples: int = 300, passes: int = 5, domain_id: int = 229, evict_mib: int = EVICT_MIB) -> dict:
    """node label -> {"warm": us of CPU per sample, "cold": the same with the caches evicted before
    each message (absent with ``evict_mib`` 0)}."""
    import rclpy
    from rclpy.serialization import serialize_message
    from rcl_interfaces.msg import SetParametersResult
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.task import Future

    import arm_graph.recorder_node as rn
    import nn_controllers.controller_node as cn
    import rule_supervisor.supervisor_node as sv
    import stanford_arm_sim.sim_node as sn
    from arm_interfaces import topics
    from arm_interfaces.cdr import JointStateWriter
    from arm_interfaces.messages import VALUES_TYPE, run_description, trajectory_msg
    from arm_interfaces.ros_qos import qos_profile
    from stanford_arm_sim.dh import ARM_JOINTS
    from std_msgs.msg import Float64MultiArray

    sim, efforts, states = _efforts_and_states(samples)
    writers = [JointStateWriter([j], 0, 0, 1) for j in ARM_JOINTS]
    commands = [[w.write(k * PERIOD_NS, [u[i]]) for i, w in enumerate(writers)] for k, u in enumerate(efforts)]
    r = sim.reference
    trajectory = serialize_message(trajectory_msg(ARM_JOINTS, PERIOD_NS, r.position, r.velocity, r.acceleration))
    evict = _Evictor(evict_mib) if evict_mib else None
    ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "--log-level", "warn"], context=ctx, domain_id=domain_id)
    out = {}
    holder = {}

    def timed(label, run_sample, reset, tail=None, end=lambda node: None):
        out[label] = {"warm": _best(run_sample, reset, passes, samples, tail=tail)}
        if evict is not None:
            out[label]["cold"] = _best(run_sample, reset, passes, samples, evict, tail)
        node = holder.pop("node")
        end(node)
        node.destroy_node()

    def replace(make):
        """A new node from ``make()``, once the one before is gone (a node's name is taken once)."""
        if "node" in holder:
            holder.pop("node").destroy_node()
        holder["node"] = node = make()
        return node

    try:
        sim_sent: list = []     # what the simulator published, sample by sample (for the recorder)

        def new_sim(sink=None):
            node = replace(lambda: sn.ArmSimNode(context=ctx, cli_args=[
                "--ros-args", "-p", "scenario:=composite", "-p", "mode:=lockstep",
                "-p", f"duration:={sim.scenario.duration:.2f}"]))
            _stub(sink, node.pub_state, node.pub_ref, node.pub_values, node.pub_clock, node.pub_status)
            node._timer.cancel()
            node.started = True
            node._publish_sample()
            return node

        def step_sim(k, take=lambda f, data: f(data)):
            node = holder["node"]
            for c in commands[k]:
                take(node._on_command, c)
            if k == samples - 1 and (node.sim.state.k != samples or node.rejected):
                raise RuntimeError(f"the simulator stepped to sample {node.sim.state.k} of {samples} "
                                   f"({node.rejected} command(s) refused)")

        # Once untimed, to keep what it sends: sample k's messages go out with k-1's last command.
        new_sim(sim_sent)
        for k in range(samples):
            sim_sent.append(k)
            step_sim(k)
        timed("arm_sim", step_sim, new_sim)

        def new_controller(controller, joint="joint_1", sink=None):
            node = replace(lambda: cn.JointControllerNode(topics.controller_node_name(joint), context=ctx, cli_args=[
                "--ros-args", "-p", f"joint:={joint}", "-p", f"controller:={controller}"]))
            _stub(sink, node.pub_cmd, node.pub_values, node.pub_status)
            node._join()
            node.reference.take(trajectory)
            node._on_run(run_description(samples + 1, PERIOD_NS, ARM_JOINTS, "composite"))
            return node

        def step_controller(k, take=lambda f, data: f(data)):
            node = holder["node"]
            take(node._on_state, states[k])
            if k == samples - 1 and (node.last_k != samples - 1 or node.assembler.refused):
                raise RuntimeError(f"{node.get_name()} answered up to sample {node.last_k} of {samples}")

        for controller in ("pid", "mrac2"):
            timed(f"controller ({controller})", step_controller, lambda c=controller: new_controller(c))

        def values_of(controller):
            """joint -> (its layout message, its values of each sample) under ``controller``."""
            got = {}
            for joint in ARM_JOINTS:
                sink = []
                node = new_controller(controller, joint, sink)
                layout = node.layout.message()
                for k in range(samples):
                    step_controller(k)
                values = topics.controller_values_topic(topics.controller_node_name(joint))
                got[joint] = layout, [d for t, d in sink if t == values]
            holder.pop("node").destroy_node()
            return got

        mrac_values = values_of("mrac2")
        arm_values = [d for d in sim_sent if isinstance(d, tuple) and d[0] == topics.ARM_VALUES]

        def answered(req):
            future = Future()
            future.set_result(SetParametersAtomically.Response(result=SetParametersResult(successful=True)))
            req.attempts += 1
            req.futures.append(future)

        def new_supervisor():
            node = replace(lambda: sv.SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "mode:=rules"]))
            _stub(None, node.pub, node.pub_settled)
            node._send = answered
            node._forget = lambda req: req.futures.clear()
            for joint, (layout, _) in mrac_values.items():
                node._on_layout(joint, layout)
            node._on_trajectory(trajectory)
            return node

        def step_supervisor(k, take):
            node = holder["node"]
            # What its subscriptions' callbacks do (SupervisorNode._join_when_ready): the state only
            # if a unit it can run reads it.
            if node.reads_state:
                take(lambda d: node.assembler.add("state", d), states[k])
            take(lambda d: node.assembler.add("values", d), arm_values[k][1])
            for joint, (_, values) in mrac_values.items():
                take(lambda d, part=f"ctrl:{joint}": node.assembler.add(part, d), values[k])
            if k == samples - 1 and (node.last_k != samples - 1 or node.assembler.refused or node.skipped):
                raise RuntimeError(f"the supervisor settled up to sample {node.last_k} of {samples}")

        timed("supervisor (rules, three mrac2 joints)", step_supervisor, new_supervisor)

        # A recorded pid graph's sample, in the order it is sent: the simulator's messages of k,
        # then each controller's values and command of k.
        pid_values = values_of("pid")
        sample_sent = [[]]      # sample 0's went out at the start, k+1's with k's last command
        for item in sim_sent:
            if isinstance(item, int):
                sample_sent.append([])
            else:
                sample_sent[-1].append(item)
        del sample_sent[samples:]
        for k, sent in enumerate(sample_sent):
            for i, joint in enumerate(ARM_JOINTS):
                sent.append((topics.controller_values_topic(topics.controller_node_name(joint)),
                             pid_values[joint][1][k]))
                sent.append((topics.JOINT_COMMANDS, commands[k][i]))
        folder = tempfile.TemporaryDirectory(prefix="bench_node_step_")

        bags = []

        def close(node):
            node._writer.close()     # its bag finished (and unlocked), as at the end of a run

        def new_recorder():
            if "node" in holder:
                close(holder["node"])
            bags.append(f"{folder.name}/bag_{len(bags)}")
            node = replace(lambda: rn.BagRecorder(context=ctx, cli_args=[
                "--ros-args", "-p", f"output:={bags[-1]}", "-p", "log_sim_time:=true"]))
            for topic in sorted({t for sent in sample_sent for t, _ in sent}):
                # As once its publishers are seen (BagRecorder._poll_graph).
                if topic not in node._types:
                    node._subscribe(topic, VALUES_TYPE, Float64MultiArray, qos_profile(topics.DATA_QOS))
                node._add_to_bag(topic, node._types[topic], [SimpleNamespace(qos_profile=qos_profile(topics.DATA_QOS))])
            node.takers = {s.topic_name: s.callback for s in node.subscriptions}
            return node

        def step_recorder(k, take):
            takers = holder["node"].takers
            for topic, data in sample_sent[k]:
                take(takers[topic], data)

        def write_batch():
            node = holder["node"]
            node._write_pending()
            if node.failure or node._writer.message_count != sum(map(len, sample_sent)):
                raise RuntimeError(f"the recorder wrote {node._writer.message_count} messages "
                                   f"of {sum(map(len, sample_sent))} ({node.failure or 'no failure'})")

        with folder:
            timed("bag_recorder (a pid graph's sample, on simulated time)", step_recorder, new_recorder, write_batch,
                  close)
    finally:
        if "node" in holder:
            holder.pop("node").destroy_node()
        rclpy.shutdown(context=ctx)
    return out


def markdown(result: dict, samples: int, passes: int, evict_mib: int = EVICT_MIB) -> str:
    if not evict_mib:
        lines = [f"| node, alone, publishes stubbed | us of CPU per sample (best of {passes} passes of {samples}) |",
                 "| --- | --- |"]
        return "\n".join(lines + [f"| {label} | {us['warm']:.1f} |" for label, us in result.items()])
    lines = [f"| node, alone, publishes stubbed | warm: us of CPU per sample (best of {passes} passes of {samples}) "
             f"| cold: the same, {evict_mib} MiB written before each message | cold / warm |",
             "| --- | --- | --- | --- |"]
    lines += [f"| {label} | {us['warm']:.1f} | {us['cold']:.1f} | {us['cold'] / us['warm']:.1f}x |"
              for label, us in result.items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_node_step", description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=300, help="samples of composite per pass")
    ap.add_argument("--passes", type=int, default=5, help="passes; the best is reported")
    ap.add_argument("--evict-mib", type=int, default=EVICT_MIB,
                    help="MiB written before each message of the cold column (0: no cold column)")
    ap.add_argument("--domain-id", type=int, default=229, help="ROS_DOMAIN_ID of the nodes (nothing is sent)")
    args = ap.parse_args(argv)
    if args.samples < 1 or args.passes < 1:
        ap.error("--samples and --passes must be at least 1")
    if args.evict_mib < 0:
        ap.error("--evict-mib must be at least 0")
    if not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    result = measure(args.samples, args.passes, args.domain_id, args.evict_mib)
    print(markdown(result, args.samples, args.passes, args.evict_mib))
    return 0


if __name__ == "__main__":
    sys.exit(main())
