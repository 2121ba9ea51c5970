"""``python -m arm_graph.bench_node_step``: each node's own work per sample, alone, without the wire (bench-only).

The lockstep rows' time per step is the wire's (arm_graph.bench_floor) plus the
nodes' own work. This measures the latter where nothing else runs: one node in
this process, its per-sample callback called directly with the serialized
messages it would take, its publishers stubbed (no DDS traffic), the thread's
CPU time per sample, the best of ``--passes`` passes of ``--samples`` samples
of composite:

- ``arm_sim``: three commands in (the efforts an in-process pid run sent), the
  plant's step, sample k+1 out (``ArmSimNode._on_command``);
- a controller (``pid`` and ``mrac2``): the state in, the law's step, the command
  and the values out (``JointControllerNode._on_state``).

Set beside a row's time per step and its floor, this says how much of the row is
the nodes' work done alone, and so how much four processes sharing two cores add.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

PERIOD_NS = 10_000_000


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


def _stub(*publishers) -> None:
    for p in publishers:
        p.publish = lambda msg: None
        p.get_subscription_count = lambda: 1    # as if recorded: every per-sample message is filled


def _best(run, reset, passes: int, samples: int) -> float:
    best = float("inf")
    for _ in range(passes):
        reset()
        t0 = time.thread_time()
        run()
        best = min(best, (time.thread_time() - t0) / samples)
    return best * 1e6


def measure(samples: int = 300, passes: int = 5, domain_id: int = 229) -> dict:
    """node label -> us of CPU per sample."""
    import rclpy
    from rclpy.serialization import serialize_message

    import nn_controllers.controller_node as cn
    import stanford_arm_sim.sim_node as sn
    from arm_interfaces.cdr import JointStateWriter
    from arm_interfaces.messages import run_description, trajectory_msg
    from stanford_arm_sim.dh import ARM_JOINTS

    sim, efforts, states = _efforts_and_states(samples)
    writers = [JointStateWriter([j], 0, 0, 1) for j in ARM_JOINTS]
    commands = [[w.write(k * PERIOD_NS, [u[i]]) for i, w in enumerate(writers)] for k, u in enumerate(efforts)]
    r = sim.reference
    trajectory = serialize_message(trajectory_msg(ARM_JOINTS, PERIOD_NS, r.position, r.velocity, r.acceleration))
    ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "--log-level", "warn"], context=ctx, domain_id=domain_id)
    out = {}
    try:
        holder = {}

        def new_sim():
            if "sim" in holder:
                holder["sim"].destroy_node()
            node = sn.ArmSimNode(context=ctx, cli_args=[
                "--ros-args", "-p", "scenario:=composite", "-p", "mode:=lockstep",
                "-p", f"duration:={samples * 0.01 + 1:.2f}"])
            _stub(node.pub_state, node.pub_ref, node.pub_values, node.pub_clock, node.pub_status)
            node._timer.cancel()
            node.started = True
            node._publish_sample()
            holder["sim"] = node

        def step_sim():
            node = holder["sim"]
            for k in range(samples):
                for c in commands[k]:
                    node._on_command(c)
            if node.sim.state.k != samples or node.rejected:
                raise RuntimeError(f"the simulator stepped to sample {node.sim.state.k} of {samples} "
                                   f"({node.rejected} command(s) refused)")

        out["arm_sim"] = _best(step_sim, new_sim, passes, samples)
        holder.pop("sim").destroy_node()
        for controller in ("pid", "mrac2"):
            def new_controller(controller=controller):
                if "ctrl" in holder:
                    holder["ctrl"].destroy_node()
                node = cn.JointControllerNode("joint_1_controller", context=ctx, cli_args=[
                    "--ros-args", "-p", "joint:=joint_1", "-p", f"controller:={controller}"])
                _stub(node.pub_cmd, node.pub_values, node.pub_status)
                node._join()
                node.reference.take(trajectory)
                node._on_run(run_description(samples + 1, PERIOD_NS, ARM_JOINTS, "composite"))
                holder["ctrl"] = node

            def step_controller():
                node = holder["ctrl"]
                for data in states:
                    node._on_state(data)
                if node.last_k != samples - 1 or node.assembler.refused:
                    raise RuntimeError(f"{controller} answered up to sample {node.last_k} of {samples}")

            out[f"controller ({controller})"] = _best(step_controller, new_controller, passes, samples)
            holder.pop("ctrl").destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return out


def markdown(result: dict, samples: int, passes: int) -> str:
    lines = [f"| node, alone, publishes stubbed | us of CPU per sample (best of {passes} passes of {samples}) |",
             "| --- | --- |"]
    lines += [f"| {label} | {us:.1f} |" for label, us in result.items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_node_step", description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=300, help="samples of composite per pass")
    ap.add_argument("--passes", type=int, default=5, help="passes; the best is reported")
    ap.add_argument("--domain-id", type=int, default=229, help="ROS_DOMAIN_ID of the nodes (nothing is sent)")
    args = ap.parse_args(argv)
    if args.samples < 1 or args.passes < 1:
        ap.error("--samples and --passes must be at least 1")
    if not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    print(markdown(measure(args.samples, args.passes, args.domain_id), args.samples, args.passes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
