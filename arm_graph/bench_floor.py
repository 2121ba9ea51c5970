"""The wire's floor under each lockstep row: the graph's own messages between bare rclpy nodes.

Issue 25 lets a goal row name what bounds it where a measured floor accounts
for at least 90 % of the row's time. For the lockstep graph that floor is what
rclpy and the DDS cost to move the graph's messages in the graph's order, with
none of our work: the same processes (or, composed, one process), the same
executor (:func:`arm_interfaces.node_runtime.make_executor`), the same topics,
types, QoS and readers, and the same messages as the nodes fill them
(:func:`arm_graph.bench_messages.sample_messages`, restamped per sample, every
one written serialized and taken raw, as the nodes do: :mod:`arm_interfaces.cdr`), but
no physics, no control law, no checks and no assembly: a "node" here counts the
messages of the current sample and, once it has them all, publishes its
prebuilt answer.

:func:`pattern` is the graph's per-sample traffic, role by role: what each
node publishes for a sample and what it must take first. It is written to
match the nodes (stanford_arm_sim/sim_node.py, nn_controllers/controller_node.py,
rule_supervisor/supervisor_node.py, arm_graph/recorder_node.py);
test/graph/test_bench_floor.py holds it to a bag the real graph recorded, topic
by topic and sample by sample.

The floor's share of a row is ``row steps/s / floor steps/s``: the fraction of
the row's time per step that the bare wire already needs.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import dataclass

RESULT_PREFIX = "BENCH_FLOOR "
# The share of a row's time the floor must account for before the row may be called bound by it.
BOUND_SHARE = 0.9


def _state_and_commands() -> frozenset:
    """The two topics the nodes publish every sample whoever listens."""
    from arm_interfaces import topics

    return frozenset((topics.JOINT_STATES, topics.JOINT_COMMANDS))


def sent(role: "Role", readers: dict) -> tuple:
    """The topics ``role`` publishes each sample, given ``readers`` (:func:`_readers`): as the nodes, which
    publish a per-sample topic nobody has matched not at all (the simulator's /clock, /reference and
    /arm_status/values, a controller's values, without recorder or supervisor), but the state and the
    commands whoever listens."""
    return tuple(t for t in role.publishes if readers.get(t, 0) or t in _state_and_commands())


@dataclass(frozen=True)
class Role:
    """One node of the skeleton: it takes ``waits`` (topic -> messages per sample) and then publishes
    ``publishes`` for that sample (the simulator: for the next one); ``lagged``: the messages of
    the sample before it also waits for (none for sample 0: a supervised controller and the
    supervisor's signal); ``raw`` takes topics serialized and never waits for them (the recorder
    every topic, the supervised simulator the signal)."""

    name: str
    publishes: tuple = ()
    waits: tuple = ()          # ((topic, count), ...)
    raw: tuple = ()            # topics taken serialized, never waited for
    lagged: tuple = ()         # ((topic, count), ...) of the sample before


# How a supervisor can take part in each sample with the same inputs (the controllers' values of k,
# power and load of k) and the same "decided at k, in force at k+1": the graph's own way and four
# others, whose floors the bench measures beside the supervised row (docs/decisions.md, 2026-12-21:
# "The supervised row against the floors of five ways to supervise").
SUPERVISED_TRAFFIC = {
    "graph": "the graph's: each controller steps k+1 once the supervisor's signal of k is in",
    "one_message": "as the graph, but each controller sends one message a sample (its values, which begin "
                   "with the command), taken by the simulator as the command and by the supervisor",
    "serial": "the simulator sends k+1 once the supervisor's signal of k is in, besides the commands; the "
              "controllers wait for nothing else (the graph's way before 2026-12-20)",
    "least": "both: one message a controller and the simulator waiting for the signal, the fewest messages "
             "(by count: 2 publishes and 5 deliveries a sample added to the MRAC graph's 4 and 6)",
    "with_simulator": "the graph's traffic, with the supervisor in the simulator's process (one process "
                      "fewer; its messages to and from the simulator stay within that process)",
}
# The ways that run a role in the simulator's process besides the simulator (the rest: one process each).
WITH_SIMULATOR = {"with_simulator": ("supervisor",)}


def pattern(joints: int = 3, supervised: bool = False, recorded: bool = False,
            traffic: str = "graph") -> tuple[Role, ...]:
    """The lockstep graph's per-sample traffic: the simulator first, as the launcher starts it last.
    ``traffic`` other than ``graph`` (supervised only) is another way to supervise
    (:data:`SUPERVISED_TRAFFIC`), with no node of the graph behind it."""
    from arm_interfaces import topics
    from stanford_arm_sim.dh import ARM_JOINTS

    if traffic not in SUPERVISED_TRAFFIC:
        raise ValueError(f"traffic must be one of {', '.join(SUPERVISED_TRAFFIC)}, got {traffic!r}")
    if traffic != "graph" and not supervised:
        raise ValueError(f"traffic {traffic!r} is a way to supervise: it needs supervised=True")
    # with_simulator is the graph's traffic; only where its roles run differs (floor_run).
    one_message, serial = traffic in ("one_message", "least"), traffic in ("serial", "least")
    controllers = [topics.controller_node_name(j) for j in ARM_JOINTS[:joints]]
    statuses = [topics.controller_values_topic(c) for c in controllers]
    # /arm_status and each controller's /<node>/status text are sent on change and once a second of
    # simulated time (every 100th sample): not per sample, so not here; /arm_run and each controller's
    # layout are sent once, before the run.
    sim_pubs = (topics.CLOCK, topics.REFERENCE, topics.ARM_VALUES, topics.JOINT_STATES)
    # Supervised, the graph's way: the simulator takes the supervisor's signal (raw) without waiting
    # for it but at the end; each controller steps k+1 once the signal of k is in. In every way
    # /supervisor/decisions goes out on change only, so it is no per-sample traffic.
    settled = ((topics.SUPERVISOR_SETTLED, 1),) if supervised else ()
    # The nodes follow the latched /reference/trajectory, sent once: per sample they take the state
    # only (the simulator still sends /reference, for tools and the bag).
    sample = ((topics.JOINT_STATES, 1),)
    commands = tuple((s, 1) for s in statuses) if one_message else ((topics.JOINT_COMMANDS, joints),)
    if serial:
        roles = [Role(topics.SIM_NODE, sim_pubs, commands + settled)]
    else:
        roles = [Role(topics.SIM_NODE, sim_pubs, commands, raw=tuple(t for t, _ in settled))]
    lagged = () if serial else settled
    roles += [Role(c, (s,) if one_message else (topics.JOINT_COMMANDS, s), sample, lagged=lagged)
              for c, s in zip(controllers, statuses)]
    if supervised:
        # The supervisor takes the state only if a decision unit it can run reads it (none bundled).
        from rule_supervisor.registry import units_read_state

        state = sample if units_read_state() else ()
        roles.append(Role(topics.SUPERVISOR_NODE, (topics.SUPERVISOR_SETTLED,),
                          state + ((topics.ARM_VALUES, 1),) + tuple((s, 1) for s in statuses)))
    if recorded:
        every = sorted({t for r in roles for t in r.publishes})
        roles.append(Role(topics.RECORDER_NODE, raw=tuple(every)))
    return tuple(roles)


class _Serialized:
    """A message the nodes publish serialized (arm_interfaces.cdr), rewritten for each sample as they
    write it: a JointState, a JointTrajectory or a Clock stamped with the sample, a Float64MultiArray
    whose first number it is."""

    def __init__(self, msg):
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from arm_interfaces.cdr import Float64ArrayWriter, JointStateWriter, ReferenceWriter, write_clock

        self.msg_type = type(msg)
        self.numbers = None
        if isinstance(msg, JointState):
            self.arrays = [list(a) for a in (msg.position, msg.velocity, msg.effort) if len(a)]
            self.writer = JointStateWriter(msg.name, len(msg.position), len(msg.velocity), len(msg.effort)).write
        elif isinstance(msg, JointTrajectory):
            pts = msg.points
            period_ns = pts[1].time_from_start.sec * 10**9 + pts[1].time_from_start.nanosec if len(pts) > 1 else 0
            self.arrays = [list(getattr(pt, a)) for pt in pts for a in ("positions", "velocities", "accelerations")]
            self.writer = ReferenceWriter(msg.joint_names, len(pts), period_ns).write
        elif isinstance(msg, Clock):
            self.arrays, self.writer = [], write_clock
        else:
            self.numbers = list(msg.data)
            self.writer = Float64ArrayWriter(len(self.numbers)).write

    def write(self, k: int, period_ns: int) -> bytes:
        if self.numbers is None:
            return self.writer(k * period_ns, *self.arrays)
        self.numbers[0] = float(k)
        return self.writer(self.numbers)


def _messages(controller: str, joints: int) -> dict:
    """topic -> the message a role publishes on it, as the graph fills it (sample 100 of composite)."""
    from arm_graph.bench_messages import sample_messages
    from arm_interfaces import topics
    from arm_interfaces.messages import settled_msg
    from stanford_arm_sim.dh import ARM_JOINTS

    m = sample_messages(controller=controller)
    out = {topics.CLOCK: _Serialized(m["/clock (rosgraph_msgs/Clock)"]),
           topics.REFERENCE: _Serialized(m["/reference (trajectory_msgs/JointTrajectory, 2 points)"]),
           topics.ARM_VALUES: _Serialized(m["/arm_status/values (std_msgs/Float64MultiArray)"]),
           topics.JOINT_STATES: _Serialized(m["/joint_states (sensor_msgs/JointState)"]),
           topics.JOINT_COMMANDS: _Serialized(m["/joint_commands (sensor_msgs/JointState, one joint)"])}
    values = m["controller values (std_msgs/Float64MultiArray)"]
    for j in ARM_JOINTS[:joints]:
        out[topics.controller_values_topic(topics.controller_node_name(j))] = _Serialized(values)
    # The supervisor's signal as rule_supervisor/supervisor_node.py writes it (the rule base: no scores).
    out[topics.SUPERVISOR_SETTLED] = _Serialized(settled_msg(0, ARM_JOINTS[:joints], [float("nan")] * joints))
    return out


class _Node:
    """One role on an rclpy node: count the current sample's messages, then publish its answer."""

    def __init__(self, role: Role, node, messages: dict, period_ns: int, steps: int, readers: dict):
        from arm_interfaces import topics
        from arm_interfaces.ros_qos import qos_profile

        self.role, self.node, self.period_ns, self.steps = role, node, period_ns, steps
        self.is_sim = role.name == topics.SIM_NODE
        qos = qos_profile(topics.DATA_QOS)
        self.pubs = [(node.create_publisher(messages[t].msg_type, t, qos), messages[t]) for t in sent(role, readers)]
        self.readers = readers      # topic -> subscriptions it must have matched before it goes on
        self.qos, self.messages = qos, messages
        self.need = sum(c for _, c in role.waits + role.lagged)
        self.first_need = sum(c for _, c in role.waits)     # sample 0: nothing of a sample before
        self.got = 0
        self.k = 0
        self.subscribed = False
        self.t0 = self.t1 = None
        # As a supervised controller does when it is built: the supervisor joins only once these match.
        for topic, _ in role.lagged:
            self._subscribe(topic)

    def _subscribe(self, topic: str) -> None:
        # Raw, as the nodes take every per-sample message: never deserialized.
        self.node.create_subscription(self.messages[topic].msg_type, topic, self._on, self.qos, raw=True)

    def matched(self) -> bool:
        return all(p.get_subscription_count() >= self.readers.get(p.topic_name, 0) for p, _ in self.pubs)

    def subscribe(self) -> None:
        for topic, _ in self.role.waits:
            self._subscribe(topic)
        for topic in self.role.raw:
            self.node.create_subscription(self.messages[topic].msg_type, topic, self._on_raw, self.qos, raw=True)
        self.subscribed = True

    def _on_raw(self, data: bytes) -> None:
        """The recorder's take: the message serialized, kept no further."""

    def _on(self, _msg) -> None:
        self.got += 1
        if self.got < (self.first_need if self.k == 0 and not self.is_sim else self.need):
            return
        self.got = 0
        if self.is_sim:
            self.k += 1
            if self.k >= self.steps:
                self.t1 = time.perf_counter()
                return
        self.publish()

    def publish(self) -> None:
        for pub, msg in self.pubs:
            pub.publish(msg.write(self.k, self.period_ns))
        if not self.is_sim:
            self.k += 1

    def start(self) -> None:
        self.t0 = time.perf_counter()
        self.publish()

    @property
    def done(self) -> bool:
        return self.t1 is not None


def _readers(roles) -> dict:
    """topic -> how many roles take it (what each publisher waits to have matched)."""
    out: dict = {}
    for r in roles:
        for t in [t for t, _ in r.waits + r.lagged] + list(r.raw):
            out[t] = out.get(t, 0) + 1
    return out


def run_roles(roles, names: list[str], controller: str, steps: int, timeout: float,
              period: float = 0.01) -> dict | None:
    """Run the roles named ``names`` of ``roles`` in this process on one executor; the simulator's
    result if it is one of them (else None once stopped by a signal or the timeout)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    from arm_interfaces import topics
    from arm_interfaces.node_runtime import StopFlag, make_executor

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    stop.install()
    executor = make_executor()
    joints = sum(1 for r in roles if r.name.endswith("_controller"))
    messages = _messages(controller, joints)
    readers = _readers(roles)
    mine = [r for r in roles if r.name in names]
    nodes = []
    for r in mine:
        node = rclpy.create_node(f"floor_{r.name}")
        executor.add_node(node)
        nodes.append(_Node(r, node, messages, int(round(period * 1e9)), steps, readers))
    sim = next((n for n in nodes if n.is_sim), None)
    deadline = time.monotonic() + timeout
    ready_since = None
    try:
        # Start-up, like the nodes: a role subscribes once each of its publishers has its readers (so
        # nothing is lost); the simulator starts 0.3 s after it has every reader and every publisher.
        if sim is not None:
            sim.subscribe()   # as the simulator node does when it is built
        while not stop and time.monotonic() < deadline and not all(n.subscribed for n in nodes if not n.is_sim):
            executor.spin_once(timeout_sec=0.01)
            for n in nodes:
                if not n.subscribed and not n.is_sim and n.matched():
                    n.subscribe()
        if sim is not None:
            while not stop and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
                ready = sim.matched() and all(s.get_publisher_count() >= 1 for s in sim.node.subscriptions)
                ready_since = (ready_since or time.monotonic()) if ready else None
                if ready_since is not None and time.monotonic() - ready_since >= 0.3:
                    break
            sim.start()
        # The run: the nodes' own spin loop (arm_interfaces.node_runtime.spin_nodes), nothing else.
        while not stop and rclpy.ok() and time.monotonic() < deadline:
            if sim is not None and sim.done:
                wall = sim.t1 - sim.t0
                return {"steps": steps, "wall_time": wall, "steps_per_second": steps / wall,
                        "roles": [r.name for r in roles], "executor": type(executor).__name__}
            executor.spin_until_future_complete(Future(), timeout_sec=0.02)
        if sim is not None:
            raise RuntimeError(f"the floor's {topics.SIM_NODE} did not finish {steps} steps within {timeout} s "
                               f"(at step {sim.k})")
        return None
    finally:
        for n in nodes:
            n.node.destroy_node()
        executor.shutdown(timeout_sec=0)
        if rclpy.ok():
            rclpy.shutdown()


def floor_run(domain_id: int, steps: int = 1200, controller: str = "pid", composed: bool = False,
              supervised: bool = False, recorded: bool = False, timeout: float = 120.0,
              traffic: str = "graph") -> dict:
    """Steps per second of :func:`pattern`'s skeleton on ``domain_id``: one process per role (but the roles
    a way runs beside the simulator, :data:`WITH_SIMULATOR`), or one for all; ``processes`` says which."""
    from arm_graph.bench_messages import _env, stop

    roles = pattern(3, supervised, recorded, traffic)
    base = [sys.executable, "-m", "arm_graph.bench_floor", "--steps", str(steps), "--controller", controller,
            "--timeout", str(timeout), "--traffic", traffic] + (["--supervised"] if supervised else []) + \
           (["--recorded"] if recorded else [])
    env = _env(domain_id)
    sim_name = roles[0].name
    beside = WITH_SIMULATOR.get(traffic, ())
    others = [] if composed else [r.name for r in roles[1:] if r.name not in beside]
    procs = [subprocess.Popen(base + ["--roles", name], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True) for name in others]
    try:
        mine = [r.name for r in roles] if composed else [sim_name, *beside]
        done = subprocess.run(base + ["--roles", ",".join(mine)], env=env, capture_output=True, text=True,
                              timeout=timeout + 30)
    finally:
        for p in procs:
            stop(p)
            p.communicate()
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(RESULT_PREFIX)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"the wire's floor failed (exit {done.returncode}): {done.stdout[-2000:]}"
                           f"{done.stderr[-2000:]}")
    out = json.loads(lines[-1][len(RESULT_PREFIX):])
    out.update(domain_id=domain_id, composed=composed, supervised=supervised, recorded=recorded,
               controller=controller, traffic=traffic, processes=[mine] + [[name] for name in others])
    return out


def share(row_steps_per_second: float, floor: dict) -> float:
    """The fraction of the row's time per step that the floor needs."""
    return row_steps_per_second / floor["steps_per_second"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_floor", description=__doc__.splitlines()[0])
    ap.add_argument("--domain-id", type=int, default=231, help="ROS_DOMAIN_ID of the run")
    ap.add_argument("--steps", type=int, default=1200, help="samples of the run (1200: the bench's 12 s)")
    ap.add_argument("--controller", default="pid", help="whose status messages the controllers send")
    ap.add_argument("--composed", action="store_true", help="every role in one process, on one executor")
    ap.add_argument("--supervised", action="store_true", help="with the supervisor's per-sample traffic")
    ap.add_argument("--recorded", action="store_true", help="with a recorder taking every topic")
    ap.add_argument("--traffic", default="graph", choices=tuple(SUPERVISED_TRAFFIC),
                    help="with --supervised: the way to supervise (graph: the graph's own)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds before giving up")
    ap.add_argument("--roles", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.steps < 1 or args.timeout <= 0:
        ap.error("--steps must be at least 1 and --timeout positive")
    if not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    if args.traffic != "graph" and not args.supervised:
        ap.error(f"--traffic {args.traffic} is a way to supervise: it needs --supervised")
    try:
        if args.roles is not None:
            roles = pattern(3, args.supervised, args.recorded, args.traffic)
            res = run_roles(roles, args.roles.split(","), args.controller, args.steps, args.timeout)
            if res is not None:
                print(RESULT_PREFIX + json.dumps(res), flush=True)
            return 0
        res = floor_run(args.domain_id, args.steps, args.controller, args.composed, args.supervised, args.recorded,
                        args.timeout, args.traffic)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"{res['steps_per_second']:.0f} steps/s ({res['steps']} steps in {res['wall_time']:.2f} s; "
          f"{', '.join(res['roles'])}; {res['executor']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
