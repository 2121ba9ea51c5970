"""Node ``joint_controller``: one control law on the graph, named ``/<joint>_controller``.

Rebuilds sample k's :class:`Observation` from ``/joint_states`` and the run's
reference (the whole of it, latched on ``/reference/trajectory`` by the
simulator before sample 0: one message per sample to take, not two), calls the
law's :meth:`step` - the same call the in-process engine makes - and publishes
the effort on ``/joint_commands`` stamped with sample k, and sample k's numbers on
``/<node>/status/values`` (``[k, the effort, the law's diagnostics record]``, as
numbers; their layout latched on ``/<node>/status/layout`` before the first
sample). The status text ``/<node>/status`` (level, message, the law's modes such
as the MRAC variant) goes out when it changes, every second of simulated time and
for the final sample ("finished"). A repeated sample (the simulator re-sends one
that seemed lost) gets the cached answer again, so the law steps exactly once per sample.
The final sample (the run description's ``final_sample``, latched on
``/arm_run`` by the simulator before sample 0) is not answered: samples are
held until the description and the reference are in. ``/arm_status`` is not read (no law uses
power or load; the observation has power on and no load).

With ``required_command_subscribers`` / ``required_status_subscribers`` /
``required_status_text_subscribers`` / ``required_parameter_event_subscribers`` set
(the launcher sets them), the node subscribes to the samples only once its command,
values, status text and parameter-event publishers have matched that many
subscribers (the simulator, the recorder, the supervisor). The layout is latched:
whoever joins later still gets it. The simulator waits for the
controllers' subscriptions, so nothing a controller publishes for sample 0 can
be lost to a subscriber that was still being matched.

With ``wait_for_supervisor`` (the launcher sets it for a supervised lockstep run)
the node steps sample k+1 only once the supervisor's ``/supervisor/settled``
signal of sample k is in: the supervisor publishes it after every variant
request of k is answered, so a request ``apply_at_sample = k+1`` is already
scheduled here when k+1 is stepped ("decided at k, in force at k+1"), while the
simulator publishes k+1 without waiting for the supervisor. A node that waits
longer than :data:`SUPERVISOR_WAIT_WARNING_S` says so in one line.

Parameters: ``joint`` (a joint name, or ``all`` for a centralized law),
``controller`` (registered type), ``control_period``, then the law's own
parameters from its schema, declared with ranges and validated on set: a
rejected value leaves the running law untouched.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_interfaces.assembly import SampleAssembler
from arm_interfaces.cdr import Float64ArrayWriter, JointStateReader
from arm_interfaces.messages import (CommandEncoder, RunReference, StatusLayout, decode_observation, heartbeat_samples,
                                     read_run_description, settled_sample, status_msg, controller_numbers)
from arm_interfaces.node_params import declare, refusal
from arm_interfaces.node_runtime import StartupError, run
from arm_interfaces.ros_qos import message_class, qos_profile
from stanford_arm_sim.dh import ARM_JOINTS

from .registry import controller_type
from .params import accepted_config, param, schema

# A supervised node that has waited this long for the supervisor's signal says so (once per sample).
SUPERVISOR_WAIT_WARNING_S = 5.0


@dataclass(frozen=True)
class ControllerNodeParams:
    """The node's own parameters; the law's follow from its config type's schema."""

    joint: str = param("joint_1", "joint this node commands, or 'all' for a centralized law",
                       read_only=True, choices=(*ARM_JOINTS, "all"))
    controller: str = param("pid", "registered controller type", read_only=True)
    control_period: float = param(0.01, "sampling period T (s); must equal the simulator's", 1e-4, 1.0,
                                  read_only=True)
    apply_at_sample: int = param(-1, "parameter changes take effect at the first sample >= this one that the "
                                 "node controls (-1: the next); set it before, or atomically with, the change",
                                 -1, 2**31 - 1)
    required_command_subscribers: int = param(
        0, "matched subscribers of /joint_commands (the simulator, the recorder) to wait for before "
        "subscribing to the samples", 0, 64, read_only=True)
    required_status_subscribers: int = param(
        0, "matched subscribers of its per-sample /<node>/status/values (the recorder, the supervisor) to wait "
        "for before subscribing to the samples", 0, 64, read_only=True)
    required_status_text_subscribers: int = param(
        0, "matched subscribers of its status text /<node>/status (the recorder) to wait for before subscribing "
        "to the samples", 0, 64, read_only=True)
    required_parameter_event_subscribers: int = param(
        0, "matched subscribers of its /parameter_events (the recorder) to wait for before subscribing "
        "to the samples", 0, 64, read_only=True)
    wait_for_supervisor: bool = param(
        False, "lockstep, supervised: step sample k+1 only once the supervisor's /supervisor/settled "
        "of sample k is in (its variant requests for k+1 answered)", read_only=True)


class JointControllerNode(Node):
    def __init__(self, node_name: str | None = None, **kwargs):
        super().__init__(node_name or "joint_controller", **kwargs)
        try:
            own = declare(self, ControllerNodeParams)
        except ValueError as exc:
            raise StartupError(f"{self.get_name()}: {exc}") from None
        self.period = own.control_period
        self.period_ns = int(round(self.period * 1e9))
        try:
            self.cls = controller_type(own.controller)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.all_names = ARM_JOINTS
        joints = (tuple(range(len(self.all_names))) if own.joint == "all"
                  else (self.all_names.index(own.joint),))
        self.specs = {s.name: s for s in schema(self.cls.config_type)}
        try:
            self.law = self.cls(declare(self, self.cls.config_type), joints, len(self.all_names), self.period)
        except ValueError as exc:
            raise StartupError(f"{self.get_name()}: {exc}") from None
        self.names = [self.all_names[j] for j in joints]
        self.command = CommandEncoder(self.names)
        self.scheduled: list[tuple[int, object]] = []   # (sample, config) waiting to take effect
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        data = qos_profile(topics.DATA_QOS)
        self.pub_cmd = self.create_publisher(JointState, topics.JOINT_COMMANDS, data)
        name = self.get_name()
        own_topics = topics.controller_topics(name)     # the text, the values, the layout (latched)
        pubs = {t: self.create_publisher(message_class(type_name), t, qos_profile(q))
                for t, (type_name, q) in own_topics.items()}
        self.pub_status, self.pub_values, self.pub_layout = (
            pubs[f(name)] for f in (topics.controller_status_topic, topics.controller_values_topic,
                                    topics.controller_layout_topic))
        # The values' layout, once and latched: before the first sample, and for whoever joins later.
        self.record_type = self.cls.diagnostics_type
        self.layout = StatusLayout.of(name, own.controller, self.names, self.record_type)
        self.values_writer = Float64ArrayWriter(len(self.layout.fields))     # the values go out serialized
        self.pub_layout.publish(self.layout.message())
        kinds = self.record_type.kinds()
        # The status text carries the law's modes: its int fields that are not counts (the MRAC
        # variant, the sliding-mode phase and line); a held command makes it a warning.
        self.modes = tuple((n, i) for i, ((n, _), kind) in enumerate(zip(self.record_type.layout(), kinds))
                           if kind == "int")
        names = self.record_type.names()
        self.held_at = names.index("held") if "held" in names and kinds[names.index("held")] == "bool" else None
        self.heartbeat = heartbeat_samples(self.period)
        self.last_text = None      # (level, message, modes) of the last status text sent
        self.last_numbers = None   # the record's numbers of the last sample stepped
        self.wrong_record = False
        n = len(self.all_names)
        self.assembler = SampleAssembler(("state",), self.period_ns, self._on_sample, self.get_logger().error,
                                         joints=self.all_names,
                                         readers={"state": JointStateReader([(self.all_names, n, n, n)]).read})
        self.final_sample = None   # from the run description: the sample not to answer
        self.reference = RunReference(self.all_names, self.period_ns, self.assembler.refuse)
        self.held = None           # (k, slot) completed before the run description and the reference came
        self.create_subscription(String, topics.ARM_RUN, self._on_run, qos_profile(topics.LATCHED_READER_QOS))
        self.last_k = -1
        self.last_command = None
        self.last_values = None
        self.reset_done = False
        self.supervised = own.wait_for_supervisor
        self.settled_k = -1        # the last sample the supervisor has settled
        self.waiting = None        # (k, slot, since, warned): assembled, waiting for the signal of k-1
        if self.supervised:
            # Subscribed from the start, so it is matched long before the supervisor joins.
            self.create_subscription(JointState, topics.SUPERVISOR_SETTLED, self._on_settled, data, raw=True)
            self.create_timer(0.5, self._check_waiting)
        self.joined = False
        self._join_timer = None
        if self._ready_to_join():
            self._join()
        else:
            self._join_timer = self.create_timer(0.02, self._join_when_ready)
        self.get_logger().info(f"{own.controller} on {', '.join(self.names)}")

    # -- start-up ----------------------------------------------------------
    def _ready_to_join(self) -> bool:
        # rclpy's Node keeps its /parameter_events publisher private; it is the one whose
        # events (a variant switch) the bag must hold, so its matches are counted too.
        events = self._parameter_event_publisher
        return (self.pub_cmd.get_subscription_count() >= self.get_parameter("required_command_subscribers").value
                and self.pub_values.get_subscription_count()
                >= self.get_parameter("required_status_subscribers").value
                and self.pub_status.get_subscription_count()
                >= self.get_parameter("required_status_text_subscribers").value
                and events.get_subscription_count()
                >= self.get_parameter("required_parameter_event_subscribers").value)

    def _join_when_ready(self) -> None:
        if self._ready_to_join():
            self._join_timer.cancel()
            self._join()

    def _join(self) -> None:
        """Subscribe to the simulator's per-sample topics (the simulator waits for this)."""
        data = qos_profile(topics.DATA_QOS)
        # Raw: read by the one JointState reader (arm_interfaces.cdr), without rosidl's Python objects.
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state, data, raw=True)
        # Raw: its size is bounded before it is parsed, and a later copy is compared byte for byte.
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, self._on_trajectory,
                                 qos_profile(topics.LATCHED_READER_QOS), raw=True)
        self.joined = True

    # -- parameters: validate in one callback, apply in another ------------
    def _validate(self, params) -> SetParametersResult:
        # The one validation of a change (refusal: build_config checks every value and the
        # config's validate()); the post-set callback only assembles the accepted values.
        for prm in params:
            if prm.name == "apply_at_sample" and prm.value >= 0 and prm.value <= self.last_k:
                return SetParametersResult(successful=False, reason=(
                    f"apply_at_sample = {prm.value} has already been controlled (last sample: {self.last_k}); "
                    "choose a later sample or -1 for the next one"))
        reason = refusal(self, self.cls.config_type, params)
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def _apply(self, params) -> None:
        # Accepted changes wait in a queue and take effect at the start of a step, never
        # half-way through one: at apply_at_sample if given, else at the next sample.
        if any(p.name in self.specs for p in params):
            values = {n: self.get_parameter(n).value for n in self.specs}
            at = self.get_parameter("apply_at_sample").value
            self.scheduled.append((at, accepted_config(self.cls.config_type, values)))
            self.scheduled.sort(key=lambda item: item[0])

    def _apply_scheduled(self, k: int) -> list:
        due = [cfg for at, cfg in self.scheduled if at <= k]
        self.scheduled = [(at, cfg) for at, cfg in self.scheduled if at > k]
        for cfg in due:
            self.law.reconfigure(cfg)
        return due

    # -- sample assembly ---------------------------------------------------
    def _on_state(self, data: bytes) -> None:
        self.assembler.add("state", data)

    def _on_trajectory(self, data: bytes) -> None:
        if self.reference.take(data) and self.held is not None:
            self._on_sample(*self.held)

    def _on_run(self, msg):
        try:
            final = read_run_description(msg, self.period_ns)["final_sample"]
        except ValueError as exc:
            self.assembler.refuse(f"{topics.ARM_RUN} message ignored: {exc}")
            return
        if self.final_sample is not None and final != self.final_sample:
            # The first description is the run's (latched before sample 0): a later one that
            # differs is not its simulator's.
            self.assembler.refuse(f"{topics.ARM_RUN} message ignored: final sample {final}, after a description "
                                  f"with final sample {self.final_sample}")
            return
        self.final_sample = final
        if self.held is not None:
            self._on_sample(*self.held)

    def _on_sample(self, k: int, slot: dict) -> None:
        if self.final_sample is None or self.reference.trajectory is None:
            self.held = (k, slot)   # lockstep: only the latest sample can still want an answer
            return
        self.held = None
        # Only running samples want a command: the final one ("finished") does not.
        if k < self.final_sample:
            self._step(k, slot)
        elif k == self.final_sample and (self.last_text is None or self.last_text[1] != "finished"):
            self._publish_text(k, "ok", "finished", self.last_numbers)

    def _on_settled(self, data: bytes) -> None:
        try:
            k = settled_sample(data, self.period_ns)
        except ValueError as exc:
            self.assembler.refuse(f"{topics.SUPERVISOR_SETTLED} message ignored: {exc}")
            return
        self.settled_k = max(self.settled_k, k)
        if self.waiting is not None and self.waiting[0] - 1 <= self.settled_k:
            k, slot = self.waiting[:2]
            self.waiting = None
            self._step(k, slot)

    def _check_waiting(self) -> None:
        if self.waiting is None or self.waiting[3]:
            return
        k, slot, since, _ = self.waiting
        if time.monotonic() - since > SUPERVISOR_WAIT_WARNING_S:
            self.waiting = (k, slot, since, True)
            self.get_logger().warning(
                f"sample {k} has waited {SUPERVISOR_WAIT_WARNING_S:g} s for the supervisor: no {topics.SUPERVISOR_SETTLED} "
                f"for sample {k - 1} (settled up to sample {self.settled_k}); is /{topics.SUPERVISOR_NODE} running?")

    def _step(self, k: int, slot: dict) -> None:
        if k == self.last_k:
            # A re-sent sample: answer it again, the law does not step twice.
            if self.last_values is not None and self.pub_values.get_subscription_count():
                self.pub_values.publish(self.last_values)
            self.pub_cmd.publish(self.last_command)
            return
        if self.supervised and k > 0 and self.settled_k < k - 1:
            # Decisions of k-1 are in force at k: step once the supervisor has settled k-1.
            since = self.waiting[2] if self.waiting is not None and self.waiting[0] == k else time.monotonic()
            self.waiting = (k, slot, since, self.waiting is not None and self.waiting[0] == k and self.waiting[3])
            return
        obs = decode_observation(slot["state"], self.reference.trajectory, None, self.period, self.period_ns)
        if not self.reset_done:
            self.law.reset(obs)
            self.reset_done = True
        if self.scheduled and self._apply_scheduled(k):
            # Per-sample events are DEBUG: a supervised run switches dozens of times.
            self.get_logger().debug(f"sample {k}: new parameters in force")
        out = self.law.step(obs)
        effort = out.effort.tolist()
        if not all(map(math.isfinite, effort)):
            self.get_logger().error(f"sample {k}: the law returned a non-finite effort {effort}; nothing sent")
            return
        t_ns = k * self.period_ns
        cmd = self.command.encode(t_ns, effort)
        # The numbers before the command: the simulator goes on to k+1 (its /clock) once it has every
        # command, and a recorder on simulated time logs these header-less numbers at the last /clock.
        numbers = self._publish_values(k, effort, out.diagnostics)
        self.pub_cmd.publish(cmd)
        self.last_k, self.last_command = k, cmd
        if numbers is None:
            return
        held = self.held_at is not None and numbers[self.held_at] == 1.0
        level, message = ("warn", "held: the law's command was not finite, its last one sent") if held \
            else ("ok", "running")
        if (level, message, tuple(numbers[i] for _, i in self.modes)) != self.last_text or not k % self.heartbeat:
            self._publish_text(k, level, message, numbers)

    def _publish_values(self, k: int, effort: list, d) -> list | None:
        """/<node>/status/values of sample k (:class:`StatusLayout`: the sample, the effort sent,
        the record ``d``'s numbers); those numbers (None, and nothing sent, for a record that is
        not the law's declared type: the latched layout cannot describe it)."""
        if type(d) is not self.record_type:
            if not self.wrong_record:
                self.wrong_record = True
                self.get_logger().error(f"sample {k}: {self.cls.name} returned {type(d).__name__} diagnostics; its "
                                        f"diagnostics_type is {self.record_type.__name__}: no values sent")
            self.last_values = None
            return None
        numbers = d.to_numbers()
        self.last_values = self.values_writer.write(controller_numbers(k, effort, numbers))
        # Only to a matched reader (the supervisor, a recorder, a tool): nobody else would get it.
        if self.pub_values.get_subscription_count():
            self.pub_values.publish(self.last_values)
        self.last_numbers = numbers
        return numbers

    def _publish_text(self, k: int, level: str, message: str, numbers) -> None:
        """/<node>/status for sample k: on change of its level, message or modes, on every
        heartbeat-th sample and for the final sample; a reader holds it until the next."""
        modes = tuple(numbers[i] for _, i in self.modes) if numbers is not None else ()
        self.last_text = (level, message, modes)
        values = {"sample": k, "controller": self.layout.controller}
        values.update((n, int(v)) for (n, _), v in zip(self.modes, modes))
        self.pub_status.publish(status_msg(k * self.period_ns, self.get_name(), level, message, values))

    def finish(self) -> None:
        if self.assembler.refused_summary():
            self.get_logger().warning(self.assembler.refused_summary())
        # 2 s for every topic together: a peer that died never acknowledges.
        deadline = time.monotonic() + 2.0
        for pub in (self.pub_cmd, self.pub_values, self.pub_status):
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                break


def default_node_name(argv) -> str:
    """``<joint>_controller`` from a ``-p joint:=...`` argument (``arm_controller`` for all)."""
    joint = "joint_1"
    for a, b in zip(argv, argv[1:]):
        if a in ("-p", "--param") and b.startswith("joint:="):
            joint = b.split(":=", 1)[1]
    return topics.controller_node_name(joint)


def main(args=None):
    import sys

    argv = sys.argv if args is None else args
    raise SystemExit(run(lambda: [JointControllerNode(default_node_name(argv))], argv))


if __name__ == "__main__":
    main()
