"""Node ``arm_sim``: the simulated Stanford arm on the graph.

Publishes, for every sample k: ``/joint_states`` (position, velocity, applied
effort), ``/reference`` (the reference at k and k+1), ``/arm_status/values``
(sample index, power, load as numbers) and ``/clock``; ``/arm_status`` (mode,
counters, run status as text) when it changes, every second of simulated time
(the heartbeat) and at the end; latches the URDF on ``/robot_description``,
the run description (final sample, layout of the values) on ``/arm_run`` and the
run's whole reference on ``/reference/trajectory`` (what the controllers and the
supervisor follow; ``/reference`` is for tools and the bag). Takes ``/joint_commands`` (JointState: joint names and
efforts, stamped with the sample they answer); a command message with any
invalid entry is refused whole (:mod:`stanford_arm_sim.commands`).

``mode = lockstep``: publish k, wait for every joint's command for k, integrate,
publish k+1 - as fast as the graph allows and reproducible bit for bit. A
supervised run (``wait_for_supervisor``) does not wait for the supervisor at
each sample (the supervised controllers do: see
:mod:`nn_controllers.controller_node`); only the last controlled sample waits
for its ``/supervisor/settled`` too, so that the run ends with every decision
made and recorded.
``mode = realtime``: a wall-clock timer at T; whatever command arrived last is
held, and a joint whose command for k is not in by the tick is a deadline miss.

The physics is :class:`stanford_arm_sim.plant.ArmSimulation`, the same object
the in-process engine steps.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import json
import math
import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from rosgraph_msgs.msg import Clock
from diagnostic_msgs.msg import DiagnosticArray
from trajectory_msgs.msg import JointTrajectory

from arm_interfaces import topics
from arm_interfaces.assembly import log_refusal
from arm_interfaces.cdr import JointStateReader
from arm_interfaces.messages import (SampleEncoder, heartbeat_samples, run_description, settled_sample, status_msg,
                                     trajectory_msg)
from arm_interfaces.node_params import declare, refusal
from arm_interfaces.node_runtime import StartupError, run
from arm_interfaces.param_schema import param
from arm_interfaces.ros_qos import qos_profile

from .commands import Refused, Stale, validate_command
from .motor import ACTUATORS
from .plant import DIVERGED, FINISHED, RUNNING, ArmSimulation, PlantConfig
from .scenario import ScenarioError, describe_events, load_scenario


def _gid(gid) -> str:
    return ".".join(f"{b:02x}" for b in gid)


# Bound on the final flush (every topic together) when the node stops.
FINISH_TIMEOUT_S = 3.0
# Logged as sample 0 goes out: the profile (arm_graph.bench_profile) begins its sampling from it.
RUN_STARTED = "graph ready: starting the run"


def _check_writable(path: str) -> None:
    """StartupError unless a file can be written at ``path`` (checked before the run, not after)."""
    import os
    from pathlib import Path

    target = Path(path)
    folder = target.parent
    if target.is_dir():
        raise StartupError(f"metrics_file {path}: is a folder")
    if not folder.is_dir():
        raise StartupError(f"metrics_file {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise StartupError(f"metrics_file {path}: folder {folder} is not writable")


@dataclass(frozen=True)
class SimParams:
    """The ``arm_sim`` node's parameters (its schema: declared, validated and documented from here)."""

    scenario: str = param("parabolic", "bundled scenario name or path to a scenario YAML", read_only=True)
    mode: str = param("lockstep", "lockstep | realtime", read_only=True, choices=("lockstep", "realtime"))
    control_period: float = param(0.01, "sampling period T (s)", 1e-4, 1.0, read_only=True)
    integration_step: float = param(0.0025, "RK4 step (s); T must be a whole multiple", 1e-5, 1.0, read_only=True)
    friction: tuple = param((0.0, 0.0, 0.0), "viscous friction B_v per joint (N m s/rad, N s/m)", read_only=True)
    effort_limits: tuple = param((0.0,), "saturation level per joint (N m, N; V with actuator dc_motor); [0.0] = "
                                 "the URDF's limits (dc_motor: the amplifier's)", read_only=True)
    actuator: str = param("torque", "what a command's effort is: torque (joint torques/forces) or dc_motor "
                          "(armature voltages of the DC motor model (2.32)-(2.33), stanford_arm_sim/motor.py)",
                          read_only=True, choices=ACTUATORS)
    duration: float = param(0.0, "run length (s); 0 = the scenario's own", 0.0, 3600.0, read_only=True)
    command_timeout: float = param(5.0, "lockstep: seconds to wait for every joint's command before the run ends "
                                   "with an error", 0.01, 600.0)
    resend_interval: float = param(0.5, "lockstep: republish a sample whose commands are overdue by this long (s)",
                                   0.01, 600.0)
    required_subscribers: int = param(1, "subscribers of /joint_states and /reference/trajectory to wait for before sample 0", 0, 64,
                                      read_only=True)
    required_values_subscribers: int = param(0, "subscribers of /arm_status/values to wait for before sample 0 (the "
                                             "supervisor, which may take no /joint_states, and a recorder)", 0, 64,
                                             read_only=True)
    required_command_publishers: int = param(1, "publishers of /joint_commands to wait for before sample 0", 0, 64,
                                             read_only=True)
    start_timeout: float = param(60.0, "seconds to wait for the graph before giving up", 0.1, 3600.0, read_only=True)
    wait_for_supervisor: bool = param(False, "lockstep, supervised: end the run only once /supervisor/settled "
                                      "of the last controlled sample is in (the controllers wait for it at every "
                                      "sample)", read_only=True)
    metrics_file: str = param("", "if set, write the run's metrics (JSON) here at the end", read_only=True)


class ArmSimNode(Node):
    """The simulator node; ``exit_code`` is None while running, then 0 (finished) or 1 (error)."""

    def __init__(self, **kwargs):
        super().__init__(topics.SIM_NODE, **kwargs)
        p = self._declare_parameters()
        try:
            original = load_scenario(p["scenario"])
            scenario = original
            if p["duration"] > 0:
                scenario = dataclasses.replace(original, duration=p["duration"])
            friction = tuple(p["friction"]) if p["friction"] else (0.0,) * scenario.joints
            limits = None if list(p["effort_limits"]) == [0.0] else tuple(p["effort_limits"])
            config = PlantConfig(control_period=p["control_period"], integration_step=p["integration_step"],
                                 friction=friction, effort_limits=limits, actuator=p["actuator"])
            self.sim = ArmSimulation(scenario, config)
        except (ScenarioError, ValueError) as exc:
            raise StartupError(str(exc)) from None
        if p["metrics_file"]:
            _check_writable(p["metrics_file"])
        lost = original.events_after(scenario.duration)
        if lost:
            # Allowed here (the front ends refuse it without --drop-late-events), never silent.
            self.get_logger().warning(f"duration {scenario.duration:g} s ends {scenario.name} before "
                                      f"{describe_events(lost)}: not applied")
        self.params = p
        self.exit_code: int | None = None
        self.names = self.sim.joint_names
        self.index = {n: i for i, n in enumerate(self.names)}
        self.period_ns = self.sim.config.period_ns
        self.realtime = p["mode"] == "realtime"
        data = qos_profile(topics.DATA_QOS)
        self.pub_state = self.create_publisher(JointState, topics.JOINT_STATES, data)
        self.pub_ref = self.create_publisher(JointTrajectory, topics.REFERENCE, data)
        self.pub_status = self.create_publisher(DiagnosticArray, topics.ARM_STATUS, data)
        self.pub_values = self.create_publisher(Float64MultiArray, topics.ARM_VALUES, data)
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, data)
        self.encoder = SampleEncoder(self.names, self.period_ns)
        e = self.encoder   # the per-sample topics published only to a matched reader (_publish_sample)
        self._if_matched = ((self.pub_clock, e.clock_of), (self.pub_ref, e.reference_of),
                            (self.pub_values, e.values_of))
        latched = qos_profile(topics.LATCHED_QOS)
        self.pub_urdf = self.create_publisher(String, topics.ROBOT_DESCRIPTION, latched)
        self.pub_urdf.publish(String(data=self.sim.arm.urdf))
        # Before sample 0: the controllers hold sample 0 until they know the final sample.
        self.pub_run = self.create_publisher(String, topics.ARM_RUN, latched)
        self.pub_run.publish(run_description(self.sim.steps, self.period_ns, self.names, scenario.name))
        # Before sample 0 too: the controllers and the supervisor follow the whole reference, taken once.
        self.pub_trajectory = self.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY, latched)
        r = self.sim.reference
        self.pub_trajectory.publish(trajectory_msg(self.names, self.period_ns, r.position, r.velocity, r.acceleration))
        self.heartbeat = heartbeat_samples(config.control_period)
        self._last_text = None    # what the last /arm_status sent said (see _publish_status)
        # Raw, read by the one JointState reader (arm_interfaces.cdr): a joint's controller commands
        # that joint, a centralized one all of them; any other JointState is read the long way.
        self.command_reader = JointStateReader([([n], 0, 0, 1) for n in self.names]
                                               + [(self.names, 0, 0, len(self.names))])
        self.sub_cmd = self.create_subscription(JointState, topics.JOINT_COMMANDS, self._on_command, data, raw=True)
        self.wait_supervisor = p["wait_for_supervisor"] and not self.realtime
        self.supervised_k = -1      # the last sample the supervisor has settled
        if self.wait_supervisor:
            # Raw: the stamp is all it needs (arm_interfaces.messages.settled_sample).
            self.sub_settled = self.create_subscription(JointState, topics.SUPERVISOR_SETTLED, self._on_settled, data,
                                                        raw=True)
        self.add_on_set_parameters_callback(self._validate_parameters)

        n = len(self.names)
        self.pending = [math.nan] * n        # commands received for the current sample (NaN: none yet)
        self.held = np.zeros(n)               # realtime: the last command of each joint
        self.rejected = 0
        self.stale = 0
        self.conflicts = 0                    # (sample, joint) pairs commanded by a second publisher
        self.other_simulators = 0             # most other arm_sim nodes seen on the domain at once
        self._next_sim_check = 0.0
        self.received: dict[int, dict] = {}   # sample -> {joint index: (first effort, commands received)}
        self.published: dict[int, int] = {}  # sample -> times it was published (re-sends included)
        self.conflicted: set = set()          # (sample, joint index) already counted as a conflict
        self._noted_k = None                  # the sample whose older entries were last forgotten
        self.deadline_misses = 0
        self.resends = 0
        self.periods: list[float] = []
        self.log_q = [self.sim.state.position.copy()]
        self.started = False
        self.ready_since = None
        self.last_publish = 0.0
        self.wall_start = None
        self._last_tick = None   # realtime: wall time of the last tick (None: clock not started)
        self.error = ""
        self._startup_deadline = time.monotonic() + p["start_timeout"]
        self._timer = self.create_timer(0.02, self._wait_for_graph)
        self.get_logger().info(
            f"scenario {scenario.name!r}: {self.sim.steps} steps of {config.control_period} s, mode {p['mode']}; "
            f"waiting for {p['required_subscribers']} subscriber(s), {p['required_values_subscribers']} of "
            f"{topics.ARM_VALUES} and {p['required_command_publishers']} command publisher(s)")

    # -- parameters -------------------------------------------------------
    def _declare_parameters(self) -> dict:
        try:
            return dataclasses.asdict(declare(self, SimParams))
        except ValueError as exc:
            raise StartupError(str(exc)) from None

    def _validate_parameters(self, params) -> SetParametersResult:
        reason = refusal(self, SimParams, params)
        return SetParametersResult(successful=reason is None, reason=reason or "")

    # -- start-up ---------------------------------------------------------
    def _check_other_simulators(self) -> None:
        """Warn once if another arm_sim is on this domain: its samples would mix with ours
        (two launches given one --domain-id). Looked at once a second."""
        now = time.monotonic()
        if now < self._next_sim_check:
            return
        self._next_sim_check = now + 1.0
        others = sum(1 for name, _ in self.get_node_names_and_namespaces() if name == topics.SIM_NODE) - 1
        if others > 0 and not self.other_simulators:
            self.get_logger().warning(
                f"{others} other {topics.SIM_NODE} node(s) on ROS_DOMAIN_ID {self.context.get_domain_id()}: their "
                f"{topics.JOINT_STATES} and commands mix with this run's; give each launch its own domain")
        self.other_simulators = max(self.other_simulators, others)

    def _wait_for_graph(self) -> None:
        self._check_other_simulators()
        p = self.params
        subs = min(self.pub_state.get_subscription_count(), self.pub_trajectory.get_subscription_count())
        values = self.pub_values.get_subscription_count()
        pubs = self.sub_cmd.get_publisher_count()
        now = time.monotonic()
        if (subs >= p["required_subscribers"] and values >= p["required_values_subscribers"]
                and pubs >= p["required_command_publishers"]):
            # Matching is not symmetric in time: give the other side a moment to match us too.
            if self.ready_since is None:
                self.ready_since = now
            if now - self.ready_since >= 0.3:
                self._timer.cancel()
                self._start()
            return
        self.ready_since = None
        if now > self._startup_deadline:
            self._timer.cancel()
            self._end(1, f"graph not ready after {p['start_timeout']} s: {subs} of {p['required_subscribers']} "
                         f"subscribers, {values} of {p['required_values_subscribers']} of {topics.ARM_VALUES}, "
                         f"{pubs} of {p['required_command_publishers']} command publishers")

    def _start(self) -> None:
        self.started = True
        self.wall_start = time.monotonic()
        self.get_logger().info(RUN_STARTED)
        self._publish_sample()
        # Lockstep throughout; in realtime mode too until every joint has answered
        # sample 0, so the clock starts on a warm graph rather than counting
        # first-call latencies (imports, allocations) as deadline misses.
        self._timer = self.create_timer(0.05, self._watchdog)

    def _start_clock(self) -> None:
        self._timer.cancel()
        self._last_tick = time.monotonic()
        self._timer = self.create_timer(self.sim.config.control_period, self._on_tick)

    # -- the step ---------------------------------------------------------
    def _counters(self) -> dict:
        s = self.sim.state
        out = {"mode": self.params["mode"], "rejected_commands": self.rejected, "stale_commands": self.stale,
               "deadline_misses": self.deadline_misses, "command_conflicts": self.conflicts}
        for i, n in enumerate(self.names):
            out[f"saturations.{n}"] = int(s.saturations[i])
            out[f"limit_hits.{n}"] = int(s.limit_hits[i])
        return out

    def _publish_sample(self, level="ok", message=RUNNING) -> None:
        obs = self.sim.observe()
        # Only to a matched reader (a recorder, the supervisor, a tool), and filled only then: the DDS
        # would send it to no one else either, but rclpy would still serialize it and Fast DDS store it.
        for pub, fill in self._if_matched:
            if pub.get_subscription_count():
                pub.publish(fill(obs))
        self._publish_status(obs.k, level, message)
        self.pub_state.publish(self.encoder.state_of(obs))
        self.published[obs.k] = self.published.get(obs.k, 0) + 1
        self.last_publish = time.monotonic()

    def _publish_status(self, k: int, level: str, message: str) -> None:
        """/arm_status for sample k if its text changed since the last one sent, on every
        heartbeat-th sample, and for the final sample: a reader holds each value until the next."""
        s = self.sim.state
        # What the text says, compared every sample; the text itself is built only when it is sent.
        text = (level, message, self.rejected, self.stale, self.deadline_misses, self.conflicts,
                s.saturations.tobytes(), s.limit_hits.tobytes())
        if text == self._last_text and k % self.heartbeat and message == RUNNING:
            return
        self._last_text = text
        self.pub_status.publish(status_msg(k * self.period_ns, topics.SIM_NODE, level, message,
                                           dict(sample=k, **self._counters())))

    def _on_command(self, data: bytes) -> None:
        if not self.started or self.exit_code is not None:
            return
        try:
            msg = self.command_reader.read(data)
        except ValueError as exc:
            self._reject(f"{topics.JOINT_COMMANDS}: {exc}")
            return
        # Judged whole before anything is applied (see stanford_arm_sim.commands).
        verdict = validate_command(msg.name, msg.effort, msg.stamp_ns, self.period_ns, self.sim.state.k, self.index)
        if isinstance(verdict, Refused):
            self._reject(verdict.reason)
            return
        if isinstance(verdict, Stale):
            # A late or repeated answer to an earlier sample: never applied to this one.
            self.stale += 1
            self._note_received(verdict.k, self._entries(msg))
            return
        self._note_received(verdict.k, verdict.entries)
        for i, effort in verdict.entries:
            self.pending[i] = effort
            if self.realtime:
                self.held[i] = effort
        if not self.realtime:
            self._advance_if_complete()
        elif self._last_tick is None and not self._missing():
            self._start_clock()

    def _entries(self, msg) -> tuple:
        return tuple((self.index[n], float(u)) for n, u in zip(msg.name, msg.effort))

    def _note_received(self, k: int, entries) -> None:
        """A second publisher commanding a joint: counted once per (sample, joint).

        A controller answers each publication of a sample once, with the same effort
        when the sample is re-sent. So a joint commanded for sample k differently, or
        more often than sample k was published, has a second publisher: a node
        answering every sample besides its controller, or a second graph on the
        domain, even one sending the very same effort. Counted in /arm_status
        (command_conflicts); the publishers are named once.
        """
        seen = self.received.setdefault(k, {})
        # None: a sample older than the window kept below (a realtime controller far behind),
        # whose publications are forgotten; its answers are judged by their effort only.
        published = self.published.get(k)
        for i, effort in entries:
            first, count = seen.get(i, (effort, 0))
            seen[i] = (first, count + 1)
            differs = first != effort and not (first != first and effort != effort)
            extra = published is not None and count + 1 > published
            if (differs or extra) and (k, i) not in self.conflicted:
                self.conflicted.add((k, i))
                self.conflicts += 1
                if self.conflicts == 1:
                    what = (f"two different commands for sample {k} ({first!r}, then {effort!r})" if differs else
                            f"{count + 1} commands for sample {k}, published {published} time(s)")
                    self._report_conflict(self.names[i], what)
        # Only the last few samples can still be answered late; forget older ones (once a sample).
        if k == self._noted_k:
            return
        self._noted_k = k
        for old in [j for j in self.received if j < k - 16]:
            del self.received[old]
        for old in [j for j in self.published if j < k - 16]:
            del self.published[old]
        if self.conflicted:
            self.conflicted = {(j, i) for j, i in self.conflicted if j >= k - 16}

    def _report_conflict(self, joint: str, what: str) -> None:
        publishers = self.get_publishers_info_by_topic(topics.JOINT_COMMANDS)
        controllers = {topics.controller_node_name(n) for n in (*self.names, None)}
        strangers = [p for p in publishers if p.node_name not in controllers] or publishers
        who = ", ".join(f"/{p.node_name.lstrip('/')} (gid {_gid(p.endpoint_gid)})" for p in strangers)
        self.get_logger().error(
            f"{joint} got {what}: a second publisher commands it; {topics.JOINT_COMMANDS} is published by "
            f"{who or 'nobody left'}; further conflicts are only counted (command_conflicts in /arm_status)")

    def _on_settled(self, data: bytes) -> None:
        if not self.started or self.exit_code is not None:
            return
        try:
            self.supervised_k = max(self.supervised_k, settled_sample(data, self.period_ns))
        except ValueError as exc:
            self._reject(f"{topics.SUPERVISOR_SETTLED}: {exc}")
            return
        self._advance_if_complete()

    def _waits_for_supervisor(self) -> bool:
        """The last controlled sample, not yet settled by the supervisor: the run ends once it is."""
        k = self.sim.state.k
        return self.wait_supervisor and k + 1 >= self.sim.steps and self.supervised_k < k

    def _advance_if_complete(self) -> None:
        if self._missing() or self._waits_for_supervisor():
            return
        self._advance(list(self.pending))

    def _missing(self) -> bool:
        """Whether a joint has no command for the current sample yet (NaN is the one float != itself)."""
        return any(u != u for u in self.pending)

    def _reject(self, why: str) -> None:
        """Count a refused message and log the first few, as every node does its refusals
        (:func:`arm_interfaces.assembly.log_refusal`): logged one by one, a flood of forged
        commands flooded the log too (2,124 lines in one run of the flood test). The count is in
        the status, the metrics and the launcher's summary."""
        self.rejected += 1
        log_refusal(self.rejected, why, self.get_logger().error)

    def _advance(self, u) -> None:
        self.pending[:] = [math.nan] * len(self.pending)
        self.sim.advance(u)
        s = self.sim.state
        self.log_q.append(s.position.copy())
        if s.status == DIVERGED:
            self._end(1, s.message)
        elif s.status == FINISHED:
            self._publish_sample(message=FINISHED)
            self._end(0, "")
        else:
            self._publish_sample()

    def _watchdog(self) -> None:
        if self.exit_code is not None:
            return
        self._check_other_simulators()
        waited = time.monotonic() - self.last_publish
        if waited > self.params["command_timeout"]:
            self._end(1, self._timeout_message())
        elif waited > self.params["resend_interval"] * (self.resends + 1):
            # A sample lost during discovery would stall the loop for good; repeat it.
            self.resends += 1
            self._publish_sample()

    def _timeout_message(self) -> str:
        """What the lockstep loop waits for, in one line (a supervised controller waits for the
        supervisor's signal of the sample before)."""
        k, timeout = self.sim.state.k, self.params["command_timeout"]
        missing = [n for n, u in zip(self.names, self.pending) if u != u]
        if not missing:
            return (f"no {topics.SUPERVISOR_SETTLED} from the supervisor for sample {k}, the last one, within "
                    f"{timeout} s (settled up to sample {self.supervised_k})")
        text = f"no command from {', '.join(missing)} for sample {k} within {timeout} s"
        if self.wait_supervisor and k > 0 and self.supervised_k < k - 1:
            text += (f"; the supervised controllers wait for the supervisor's {topics.SUPERVISOR_SETTLED} of sample "
                     f"{k - 1} (settled up to sample {self.supervised_k})")
        return text

    def _on_tick(self) -> None:
        if self.exit_code is not None:
            return
        self._check_other_simulators()
        now = time.monotonic()
        self.periods.append(now - self._last_tick)
        self._last_tick = now
        missing = np.isnan(np.array(self.pending))
        self.deadline_misses += int(missing.sum())
        u = np.where(missing, self.held, self.pending)
        self._advance(u)

    # -- the end ----------------------------------------------------------
    def metrics(self) -> dict:
        from stanford_arm_sim.metrics import tracking_metrics  # the same metrics as arm_experiment

        s = self.sim.state
        q = np.array(self.log_q)
        ref = self.sim.reference.position[:len(q)]
        t = np.arange(len(q)) * self.sim.config.control_period
        out = tracking_metrics(t, q, ref, s.saturations)
        wall = (time.monotonic() - self.wall_start) if self.wall_start else 0.0
        out.update(scenario=self.sim.scenario.name, mode=self.params["mode"], steps=int(s.k), status=s.status,
                   message=self.error, limit_hits=s.limit_hits.tolist(), rejected_commands=self.rejected,
                   stale_commands=self.stale, deadline_misses=self.deadline_misses, resends=self.resends,
                   command_conflicts=self.conflicts, other_simulators=self.other_simulators,
                   wall_time=wall, steps_per_second=(s.k / wall if wall > 0 else None))
        if self.periods:
            jitter = np.abs(np.array(self.periods) - self.sim.config.control_period)
            out["period_jitter_p99"] = float(np.percentile(jitter, 99))
            out["period_jitter_max"] = float(jitter.max())
        return out

    def _end(self, code: int, error: str) -> None:
        if self.exit_code is not None:
            return
        self._timer.cancel()
        self.error = error
        s = self.sim.state
        if error:
            if s.status == RUNNING:
                s.status = "failed"
            self.get_logger().error(error)
            t_ns = s.k * self.period_ns
            self.pub_status.publish(status_msg(t_ns, "arm_sim", "error", s.status,
                                               dict(self._counters(), sample=s.k, error=error)))
        else:
            self.get_logger().info(f"finished {s.k} steps")
        path = self.params["metrics_file"]
        if path:
            try:
                with open(path, "w") as f:
                    json.dump(self.metrics(), f, indent=2)
            except OSError as exc:
                self.get_logger().error(f"cannot write metrics_file {path}: {exc.strerror or exc}")
                code = max(code, 1)
        self.exit_code = code

    def finish(self) -> None:
        """Make sure the subscribers (the recorder above all) have every message.

        At most FINISH_TIMEOUT_S in all: a subscriber that died without leaving the
        graph never acknowledges, and waiting for it per topic made the stop take 20 s.
        """
        deadline = time.monotonic() + FINISH_TIMEOUT_S
        for pub in (self.pub_state, self.pub_ref, self.pub_values, self.pub_status, self.pub_clock, self.pub_run,
                    self.pub_trajectory):
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f"not every subscriber of {pub.topic_name} acknowledged the last "
                                          f"messages within {FINISH_TIMEOUT_S} s")
                break


def main(args=None):
    raise SystemExit(run(lambda: [ArmSimNode()], args))


if __name__ == "__main__":
    main()
