"""Node ``supervisor``: picks each joint's MRAC variant and sets it through the parameter service.

Every sample k it gathers ``/arm_status/values`` (power and load of k, as numbers),
``/joint_states`` only if a decision unit it can run reads the plant's state (none of
the bundled ones does: :attr:`rule_supervisor.base.Supervisor.reads_state`), and each joint
controller's ``/<joint>_controller/status/values``
(the command and the diagnostics record of k, as numbers, read by the layout the controller
latched on ``/<joint>_controller/status/layout``, which is checked once, as it comes),
with the reference of k and k+1 from the run's whole reference (latched on
``/reference/trajectory``),
asks its decision unit (:mod:`rule_supervisor.registry`: the rule base or the
trained classifier) for every joint's variant, and for each joint whose
variant changes sends that controller a ``SetParametersAtomically`` request
``apply_at_sample = k+1, variant = v``. A refused or unanswered request is
logged and retried up to ``max_retries`` times, never stopping the run; an
answer to any attempt settles it (a reply that was only slow still counts).

Once every request of k is settled it publishes, in this order:

- on ``/supervisor/decisions`` (``DiagnosticArray``), an entry for each joint
  whose decision differs from its last one published (variant, rule, mode or
  request outcome): only changes, nothing on most samples;
- on ``/supervisor/settled`` (``sensor_msgs/JointState`` stamped t_k), the
  completion signal of k: the joints decided on at k and each one's score.

A decision of every joint at every sample is the last entry up to that sample
with the signal's score (:func:`arm_graph.bag_analysis.run_log_from_bag`). In
lockstep each supervised controller steps k+1 only once the signal of k is in
(its ``wait_for_supervisor``), so the request ``apply_at_sample = k+1`` it
answered is in force at k+1, deterministically, while the simulator goes on
without waiting for the supervisor: only a sample with a switch pays the
parameter round trip.

The node subscribes to the samples only once every supervised controller's
parameter service is ready and its layout is in, its signal publisher has matched
``required_subscribers`` subscribers (the controllers, the simulator, the
recorder) and its decisions publisher ``required_decision_subscribers`` (the
recorder); the launcher sets both. The simulator counts it among the
subscribers it waits for, so the run cannot start before the supervisor can
reach the controllers (slow discovery would otherwise turn the first requests
into timeouts) nor before its first signal can reach them.

``mode`` (``rules`` | ``classifier`` | ``off``) can be changed at any time; the
new unit starts at the next sample from the variants then in force. It is built
(its files read) when the parameter is set, so a unit that cannot be built is
refused with the reason, and the sample callback never reads a file.

A request given up on (no answer after every retry) may still be answered
later: a late "set" is logged and taken as in force, so the supervisor's view
of each joint's variant follows the controller's.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_interfaces.assembly import SampleAssembler
from arm_interfaces.cdr import Float64ArrayData, JointStateReader, read_float64_array
from arm_interfaces.messages import (RunReference, SettledEncoder, StatusLayout, decode_observation,
                                     decode_observation_without_state, read_status_layout, stamp)
from arm_interfaces.diagnostics import MracDiagnostics
from arm_interfaces.node_params import declare, refusal
from arm_interfaces.node_runtime import StartupError, run
from arm_interfaces.param_schema import param
from arm_interfaces.ros_qos import qos_profile

from arm_interfaces.param_file import read_params_file
from stanford_arm_sim.dh import ARM_JOINTS

from .base import unit_observation, variant_switches
from .registry import build_supervisor, supervisor_names, units_read_state

MODES = ("rules", "classifier", "off")
# The variant a controller that reports no MRAC diagnostics is taken to run (its estimates zero).
NEUTRAL_VARIANT = 2


def _int_param(name: str, value: int) -> Parameter:
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value))


@dataclass(frozen=True)
class SupervisorParams:
    """The ``supervisor`` node's parameters (its schema: declared, validated and documented from here)."""

    mode: str = param("rules", "decision unit: rules | classifier | off", choices=MODES)
    joints: tuple = param(ARM_JOINTS, "joints to supervise; their controllers are /<joint>_controller",
                          read_only=True)
    control_period: float = param(0.01, "sampling period T (s)", 1e-4, 1.0, read_only=True)
    lockstep: bool = param(True, "decisions of sample k apply at k+1 (the supervised controllers wait for "
                           "/supervisor/settled of k); false: apply at the next sample each controller reaches",
                           read_only=True)
    service_timeout: float = param(2.0, "seconds to wait for a controller's answer before retrying", 0.01, 60.0)
    max_retries: int = param(3, "retries of a refused or unanswered request before giving up on it", 0, 100)
    required_subscribers: int = param(0, "matched subscribers of /supervisor/settled (the controllers, the "
                                      "simulator, the recorder) to wait for before subscribing to the samples",
                                      0, 64, read_only=True)
    required_decision_subscribers: int = param(0, "matched subscribers of /supervisor/decisions (the recorder) "
                                               "to wait for before subscribing to the samples", 0, 64,
                                               read_only=True)
    params_file: str = param("", "decision units' thresholds/weights file (empty: the bundled one)", read_only=True)
    selection: str = param("", "rule base and classifier: per_joint (each joint its own control) or common (one selection for "
                           "all joints, as in Sec. 3.5.4); empty: the parameter file's", read_only=True)

    def validate(self) -> None:
        joints = list(self.joints)
        if not joints or any(j not in ARM_JOINTS for j in joints) or len(set(joints)) != len(joints):
            raise ValueError(f"joints must be distinct names among {', '.join(ARM_JOINTS)}, got {joints!r}")


class _Request:
    """One variant change on its way to a controller."""

    def __init__(self, joint: str, variant: int, k: int):
        self.joint, self.variant, self.k = joint, variant, k
        self.attempts = 0
        self.futures = []     # one per attempt sent; the first answer settles the request
        self.sent_at = 0.0
        self.outcome = ""   # "" while pending, then "set", "refused: ...", "timeout"


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__(topics.SUPERVISOR_NODE, **kwargs)
        try:
            p = declare(self, SupervisorParams)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        mode = p.mode
        self.joints = list(p.joints)
        self.period = p.control_period
        self.period_ns = int(round(self.period * 1e9))
        self.lockstep = p.lockstep
        self.params_file = p.params_file or None
        self.unit_overrides = {"selection": p.selection} if p.selection else {}
        self.unit = None
        self.mode = None
        self._next = None     # (mode, unit) built when `mode` was set, in force from the next sample
        try:
            if self.params_file is not None:
                # Checked even in mode off: a later switch to rules must not find it broken.
                if not Path(self.params_file).is_file():
                    raise ValueError(f"params_file {self.params_file} not found")
                read_params_file(self.params_file)
            self.unit, self.mode = self._build(mode), mode
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._commit)

        data = qos_profile(topics.DATA_QOS)
        self.pub = self.create_publisher(DiagnosticArray, topics.SUPERVISOR_DECISIONS, data)
        self.pub_settled = self.create_publisher(JointState, topics.SUPERVISOR_SETTLED, data)
        self.settled = SettledEncoder()     # the signal goes out serialized, written in one struct call
        self.param_clients = {j: self.create_client(SetParametersAtomically,
                                              f"/{topics.controller_node_name(j)}/set_parameters_atomically") for j in self.joints}
        # The state only if a unit it may run reads it (the rule base and the classifiers do not).
        self.reads_state = units_read_state()
        parts = (["state"] if self.reads_state else []) + ["values"] + [f"ctrl:{j}" for j in self.joints]
        self.assembler = SampleAssembler(parts, self.period_ns, self._on_sample, self.get_logger().error,
                                         joints=ARM_JOINTS,
                                         readers={"state": JointStateReader([(ARM_JOINTS, *(len(ARM_JOINTS),) * 3)]).read,
                                                  "values": read_float64_array,
                                                  **{f"ctrl:{j}": read_float64_array for j in self.joints}},
                                         checks={f"ctrl:{j}": (lambda m, j=j: self._values(j, m)) for j in self.joints})
        self.layouts: dict[str, StatusLayout] = {}   # joint -> its controller's layout (the first that read)
        for j in self.joints:
            # Latched: taken whenever the controller publishes it, before or after this node starts.
            self.create_subscription(String, topics.controller_layout_topic(topics.controller_node_name(j)),
                                     lambda m, j=j: self._on_layout(j, m), qos_profile(topics.LATCHED_READER_QOS))
        self.reference = RunReference(ARM_JOINTS, self.period_ns, self.assembler.refuse)
        self.held = None                        # (k, slot) complete before the reference came
        self.variants: dict[str, int] = {}      # the variant each joint will use at the next sample
        self.started = False
        self.current = None                     # (k, decisions, requests) being settled
        self.last_k, self.last_msgs = -1, ()
        self.published: dict[str, tuple] = {}   # joint -> its decision as last published (on change)
        self.foreign: set[str] = set()          # joints whose controller is not an MRAC
        self.refusals = 0
        self.timeouts = 0
        self.skipped = 0                        # samples that arrived while one was being settled
        self.given_up: list[_Request] = []      # requests settled as failed, whose answers may still come
        self.create_timer(0.02, self._check_requests)
        self.joined = False
        self._waiting_since = time.monotonic()
        self._join_timer = self.create_timer(0.05, self._join_when_ready)
        self.get_logger().info(f"supervising {', '.join(self.joints)} with {mode}")

    # -- start-up ----------------------------------------------------------
    def _join_when_ready(self) -> None:
        """Subscribe to the samples once every controller's parameter service is ready and the
        signal and the decisions have their subscribers."""
        missing = [f"the parameter service of /{topics.controller_node_name(j)}" for j, c in self.param_clients.items()
                   if not c.service_is_ready()]
        missing += [topics.controller_layout_topic(topics.controller_node_name(j)) for j in self.joints
                    if j not in self.layouts]
        for pub, name in ((self.pub_settled, "required_subscribers"), (self.pub, "required_decision_subscribers")):
            required = self.get_parameter(name).value
            if pub.get_subscription_count() < required:
                missing.append(f"{required} subscriber(s) of {pub.topic_name}")
        if missing:
            if self._waiting_since is not None and time.monotonic() - self._waiting_since > 10.0:
                self._waiting_since = None    # say it once
                self.get_logger().warning(f"still waiting for {', '.join(missing)}")
            return
        self._join_timer.cancel()
        data = qos_profile(topics.DATA_QOS)
        # Raw: read by the one JointState reader (arm_interfaces.cdr), without rosidl's Python objects.
        if self.reads_state:
            self.create_subscription(JointState, topics.JOINT_STATES, lambda d: self.assembler.add("state", d), data,
                                     raw=True)
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, self._on_trajectory,
                                 qos_profile(topics.LATCHED_READER_QOS), raw=True)
        # The numbers raw too (arm_interfaces.cdr.read_float64_array).
        self.create_subscription(Float64MultiArray, topics.ARM_VALUES, lambda d: self.assembler.add("values", d), data,
                                 raw=True)
        for j in self.joints:
            self.create_subscription(Float64MultiArray, topics.controller_values_topic(topics.controller_node_name(j)),
                                     lambda d, j=j: self.assembler.add(f"ctrl:{j}", d), data, raw=True)
        self.joined = True
        self.get_logger().info("every controller's parameter service is ready: subscribed to the samples")

    # -- mode -------------------------------------------------------------
    def _build(self, mode: str):
        """The decision unit of ``mode`` (None for off); ValueError if its files are unusable."""
        return None if mode == "off" else build_supervisor(mode, self.joints, self.period, self.params_file,
                                                           self.unit_overrides)

    def _validate(self, params) -> SetParametersResult:
        """On-set: check only. A new mode's unit is built here to learn whether it can be (its
        files read), then dropped; :meth:`_commit` builds the one that runs."""
        reason = refusal(self, SupervisorParams, params)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "mode" and p.value != self.mode:
                if p.value != "off" and p.value not in supervisor_names():
                    return SetParametersResult(successful=False, reason=f"no decision unit {p.value!r}")
                try:
                    self._build(p.value)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=f"mode {p.value}: {exc}")
        return SetParametersResult(successful=True)

    def _commit(self, params) -> None:
        """Post-set: the accepted mode's unit, in force from the next sample. Built here, not in
        the sample callback: reading the classifier's weights there held up sample k's
        decisions (and, in lockstep, the whole graph)."""
        for p in params:
            if p.name != "mode":
                continue
            if p.value == self.mode:
                self._next = None      # back to the unit in force: no switch (it keeps its state)
                continue
            try:
                self._next = p.value, self._build(p.value)
            except ValueError as exc:   # its files changed since the on-set check: keep the unit in force
                self.get_logger().error(f"mode {p.value}: {exc}; {self.mode} stays in force")

    # -- the step ----------------------------------------------------------
    def _on_trajectory(self, data: bytes) -> None:
        if self.reference.take(data) and self.held is not None:
            held, self.held = self.held, None
            self._on_sample(*held)

    def _on_sample(self, k: int, slot: dict) -> None:
        if k == self.last_k:
            # A re-sent sample: the decisions stand, say them again.
            for pub, msg in self.last_msgs:
                pub.publish(msg)
            return
        if self.current is not None:
            if k == self.current[0]:
                # The simulator re-sent the sample being settled; its decisions follow once settled.
                return
            # Realtime does not wait for the decisions: a sample that arrives while the
            # previous one's requests are out is skipped, as expected, and counted. In
            # lockstep the controllers wait for every signal, so this is a fault.
            self.skipped += 1
            if self.lockstep:
                self.get_logger().error(f"sample {k} arrived while sample {self.current[0]} is still being settled")
            elif self.skipped == 1:
                self.get_logger().warning(f"sample {k} arrived while sample {self.current[0]} is still being "
                                          "settled: skipped (realtime does not wait for decisions; "
                                          "skipped samples are counted and reported at the end)")
            return
        if self.reference.trajectory is None:
            self.held = (k, slot)   # latched before sample 0: it follows the first sample at the latest
            return
        if self.reads_state:
            obs = decode_observation(slot["state"], self.reference.trajectory, slot["values"], self.period,
                                     self.period_ns)
        else:
            obs = decode_observation_without_state(k, self.reference.trajectory, slot["values"], self.period)
        diags = {j: slot[f"ctrl:{j}"] for j in self.joints}
        if not self.started:
            self.variants = {j: diags[j].variant for j in self.joints}
            self.started = True
        switched = self._next is not None
        if switched:
            (self.mode, self.unit), self._next = self._next, None
        if self.reads_state and self.unit is not None:
            obs = unit_observation(self.unit, obs)    # what the engine hands the unit
        if self.unit is not None and (switched or k == 0):
            self.unit.reset(obs, dict(self.variants))
        decisions = [] if self.unit is None else self.unit.decide(obs, diags)
        requests = []
        for d in variant_switches(decisions, dict(self.variants)):
            req = _Request(d.joint, d.variant, k)
            self._send(req)
            requests.append(req)
        self.current = (k, decisions, requests)
        self._check_requests()

    def _on_layout(self, joint: str, msg: String) -> None:
        """A controller's latched layout: the first one that reads is its controller's (it is
        latched before the controller's first sample); a later one that differs is refused."""
        node = topics.controller_node_name(joint)
        try:
            layout = read_status_layout(msg)
            if layout.node != node or layout.joints != (joint,):
                raise ValueError(f"layout of {layout.node} for {', '.join(layout.joints)}; {node}'s for {joint} expected")
        except ValueError as exc:
            self.assembler.refuse(f"{topics.controller_layout_topic(node)} message ignored: {exc}")
            return
        if joint in self.layouts:
            if layout != self.layouts[joint]:
                self.assembler.refuse(f"{topics.controller_layout_topic(node)} message ignored: a layout of "
                                      f"{layout.record} after one of {self.layouts[joint].record}")
            return
        self.layouts[joint] = layout
        if layout.fields != StatusLayout.of(node, layout.controller, (joint,), MracDiagnostics).fields:
            # A controller that is not an MRAC (a stale or foreign node): neutral estimates, so the
            # run goes on and its refusals are logged.
            self.foreign.add(joint)
            self.get_logger().error(f"/{node} reports no MRAC estimates (its values are {layout.controller}'s "
                                    f"{layout.record}); its rule inputs are neutral and it will likely refuse variants")

    def _values(self, joint: str, msg: Float64ArrayData) -> tuple[int, MracDiagnostics]:
        """(k, the MRAC record) of a controller's values message, checked against its layout
        (ValueError: the assembler counts and skips it); a foreign controller's, neutral estimates."""
        layout = self.layouts[joint]
        if joint in self.foreign:
            k, _ = layout.check(msg)
            return k, MracDiagnostics(variant=NEUTRAL_VARIANT, command=msg.data[1])
        k, _ = layout.check(msg, typed=False)
        return k, MracDiagnostics.from_numbers(layout.record_numbers(msg.data))

    def _send(self, req: _Request) -> None:
        client = self.param_clients[req.joint]
        req.attempts += 1
        req.sent_at = time.monotonic()
        if not client.service_is_ready():
            return
        at = req.k + 1 if self.lockstep else -1
        # The same request every attempt, so that answering it twice changes nothing.
        future = client.call_async(SetParametersAtomically.Request(
            parameters=[_int_param("apply_at_sample", at), _int_param("variant", req.variant)]))
        # Settled as soon as answered: the 20 ms timer alone made every switch wait up to 20 ms
        # (the controllers wait for the sample's signal), and it still times out what is not answered.
        future.add_done_callback(self._on_answer)
        req.futures.append(future)

    def _on_answer(self, _future) -> None:
        self._check_requests()

    def _forget(self, req: _Request) -> None:
        """Stop waiting for ``req``'s other copies (the client would keep them pending forever)."""
        client = self.param_clients[req.joint]
        for f in req.futures:
            client.remove_pending_request(f)
        req.futures = []

    def _check_late_answers(self) -> None:
        for req in list(self.given_up):
            answered = [f for f in req.futures if f.done()]
            if not answered:
                continue
            result = answered[0].result().result
            self._forget(req)
            self.given_up.remove(req)
            if result.successful:
                # The controller took it (from sample k+1 in lockstep): so must the supervisor's view.
                self.variants[req.joint] = req.variant
                self.get_logger().warning(f"sample {req.k}: /{topics.controller_node_name(req.joint)} answered late: variant "
                                          f"{req.variant} was set after all (the decisions say {req.outcome})")

    def _check_requests(self) -> None:
        if self.given_up:
            self._check_late_answers()
        if self.current is None:
            return
        k, decisions, requests = self.current
        if requests:    # most samples switch nothing: nothing to settle
            self._settle(k, requests)
        if all(r.outcome for r in requests):
            self._publish(k, decisions, {r.joint: r for r in requests})
            self.current = None

    def _settle(self, k: int, requests: list) -> None:
        """Each request of sample k answered, refused or timed out since the last look: its
        outcome, a retry, or nothing yet."""
        timeout = self.get_parameter("service_timeout").value
        retries = self.get_parameter("max_retries").value
        now = time.monotonic()
        for req in requests:
            if req.outcome:
                continue
            answered = [f for f in req.futures if f.done()]
            if answered:
                req.futures = [f for f in req.futures if not f.done()]
                result = answered[0].result().result
                if result.successful:
                    req.outcome = "set"
                    self.variants[req.joint] = req.variant
                    self._forget(req)
                    for old in [g for g in self.given_up if g.joint == req.joint]:
                        self._forget(old)     # answered in order: the newer request is the last word
                        self.given_up.remove(old)
                    continue
                self.refusals += 1
                self.get_logger().error(f"sample {k}: /{topics.controller_node_name(req.joint)} refused variant {req.variant}: "
                                        f"{result.reason}")
                failure = f"refused: {result.reason}"
            elif now - req.sent_at > timeout:
                self.timeouts += 1
                self.get_logger().error(f"sample {k}: /{topics.controller_node_name(req.joint)} did not answer within {timeout} s")
                failure = "timeout"
            else:
                continue
            if req.attempts > retries:
                req.outcome = failure
                self.get_logger().error(f"sample {k}: gave up on variant {req.variant} for /{topics.controller_node_name(req.joint)} "
                                        f"after {req.attempts} attempt(s) ({failure}); it keeps variant "
                                        f"{self.variants.get(req.joint)}")
                if req.futures:
                    self.given_up.append(req)   # copies still unanswered: a late answer is taken
            else:
                self._send(req)

    def _publish(self, k: int, decisions, requests: dict) -> None:
        """The decisions of k that changed, then the signal that k is settled (see the module)."""
        t_ns = k * self.period_ns
        sent = []
        changed = []
        for d in decisions:
            req = requests.get(d.joint)
            outcome = "none" if req is None else req.outcome
            decision = (int(d.variant), d.source, self.mode, outcome)
            if self.published.get(d.joint) == decision:
                continue
            self.published[d.joint] = decision
            st = DiagnosticStatus(level=DiagnosticStatus.OK if outcome in ("none", "set") else DiagnosticStatus.ERROR,
                                  name=d.joint, message=d.source, hardware_id=self.mode)
            st.values = [KeyValue(key="sample", value=str(k)), KeyValue(key="variant", value=str(d.variant)),
                         KeyValue(key="score", value=repr(float(d.score))),
                         KeyValue(key="in_force_from", value=str(k + 1)),
                         KeyValue(key="request", value=outcome)]
            changed.append(st)
        if changed:
            # Built only when a decision changed: most samples change none.
            msg = DiagnosticArray(status=changed)
            msg.header.stamp = stamp(t_ns)
            self.pub.publish(msg)
            sent.append((self.pub, msg))
        signal = self.settled.encode(t_ns, [d.joint for d in decisions], [d.score for d in decisions])
        self.pub_settled.publish(signal)
        sent.append((self.pub_settled, signal))
        self.last_k, self.last_msgs = k, tuple(sent)

    def finish(self) -> None:
        if self.skipped:
            self.get_logger().warning(f"{self.skipped} sample(s) skipped while an earlier one was being settled")
        if self.assembler.refused_summary():
            self.get_logger().warning(self.assembler.refused_summary())
        deadline = time.monotonic() + 2.0    # for both topics together: a peer that died never acknowledges
        for pub in (self.pub, self.pub_settled):
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                break


def main(args=None):
    raise SystemExit(run(lambda: [SupervisorNode()], args))


if __name__ == "__main__":
    main()
