"""The ``bag_recorder`` node: records topics of the graph, as received on the wire, into a bag.

Parameters:

``output`` (string, required)
    The bag folder to create (``<output>/<name>_0.mcap`` and ``metadata.yaml``).
``topics`` (string array, default empty)
    Topics to record. Empty records every topic: the graph's own topics
    (:data:`arm_interfaces.topics.GRAPH_TOPICS`) are subscribed at start, so the
    recorder is matched before the simulator publishes (the latched ones,
    ``/robot_description`` and ``/arm_run``, transient local: it gets them
    whenever it joins), and any other topic
    is added as soon as the graph shows a publisher for it.
``overwrite`` (bool, default false)
    Replace an existing ``output`` folder instead of refusing to start, but only
    if it is a bag this recorder wrote (:func:`arm_graph.bag.bag_files`): any
    other folder or file is refused at start (exit code 2) and left untouched.
``custom_data`` (string array, default empty)
    ``KEY=VALUE`` pairs stored in ``metadata.yaml``'s ``custom_data``, as
    ``ros2 bag record --custom-data`` does; ``arm_launch`` stores what the run
    is (scenario, controller, supervisor, mode, control period).
``log_sim_time`` (bool, default false)
    Log each message at the simulated time it belongs to (``ros2 bag record
    --use-sim-time``; :class:`arm_graph.sim_time.SimLogTime`: ``/clock``, else
    the message's header stamp) instead of the wall-clock time it was received.
    ``arm_launch`` turns it on in lockstep, where wall-clock receive times say
    only how fast the machine was. ``custom_data`` records which one the bag
    uses: ``time_basis`` is ``sim_time`` or ``receive_time``.
``compression`` (string, default ``none``)
    MCAP chunk compression: ``none`` (rosbag2's default) or ``zstd`` (about 4x
    smaller; rosbags, Foxglove and every tool of this project read it).

At the end ``custom_data`` also gets ``run_status``: the message of the
simulator's last recorded ``/arm_status`` (``finished``, or how far the run got),
for ``arm_bag_info``.

SIGINT, SIGTERM and SIGHUP stop recording cleanly: pending messages are
drained (until the topics are quiet for 0.3 s; a topic that delivers more
than its queue held is being published to after the run, and is warned about
instead of waited for), the MCAP file is finished and
``metadata.yaml`` is written last. The
file is synced about once a second, so a SIGKILL loses at most the last second
(``arm_bag_repair`` restores the rest). Exit code 2 means bad parameters.

Each message is taken as it came on the wire (a raw subscription: never
deserialized) and kept in a list; the list goes to the writer in one batch
(:meth:`~arm_graph.bag.BagWriter.write_many`) at each sync, before a topic is
added and when it reaches :data:`BATCH_MAX`, so the MCAP file holds the same
records in the same order as writing each message on arrival, for less work
per message. A message's simulated log time (:class:`~arm_graph.sim_time.SimLogTime`,
which depends only on the messages before it, in arrival order) is worked out
when its batch is written, not as it arrives: in a running graph each arrival
finds the caches cold, so every line run per message costs several times what
it costs in a loop (``python -m arm_graph.bench_node_step``'s cold column).
"""
from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from arm_interfaces.node_params import declare
from arm_interfaces.node_runtime import StartupError, run
from arm_interfaces.param_schema import param
from .bag import BagError, BagExistsError, BagWriteError, BagWriter, OfferedQos, TopicSpec, message_definition
from .sim_time import RECEIVE_TIME, SIM_TIME, TIME_BASIS_KEY, SimLogTime, starts_with_header
from arm_interfaces.ros_qos import message_class, qos_profile
from arm_interfaces.topics import (ARM_STATUS, DATA_QOS, GRAPH_TOPICS, LATCHED_QOS, LATCHED_READER_QOS, RECORDER_NODE,
                                   SIM_NODE)

GRAPH_POLL_S = 0.2
SYNC_PERIOD_S = 1.0
# How long the stream must stay quiet after a stop request before the bag is closed. What was
# published before the stop is at most a subscription's queue (its depth) per topic, so a topic
# that delivers more than that during the drain is being published to now (another program on
# the domain, a flood of forged messages): it no longer keeps the drain going, else the bag, and
# the launch, would wait for it forever. DRAIN_MAX_S bounds the rest (a queue without depth).
DRAIN_IDLE_S = 0.3
DRAIN_MAX_S = 60.0
# Messages kept before they go to the writer in one batch (besides at each sync).
BATCH_MAX = 4096
RUN_STATUS_KEY = "run_status"


def offered_qos(profile: QoSProfile) -> OfferedQos:
    """An rclpy QoS profile as the bag stores it."""
    return OfferedQos(
        history=profile.history.short_key, depth=profile.depth,
        reliability=profile.reliability.short_key, durability=profile.durability.short_key,
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.short_key,
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def request_matching(offers: list[QoSProfile]) -> QoSProfile:
    """A subscription QoS that matches every offer, as rosbag2 adapts it.

    Reliable and transient local only when every publisher offers them
    (a reliable or transient-local request would not match the others).
    """
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DATA_QOS.depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class RecorderParams:
    """The ``bag_recorder`` node's parameters; read only: the recording is set up once, at start."""

    output: str = param("", "bag folder to create (required)", read_only=True)
    topics: tuple[str, ...] = param((), "topics to record; empty records every topic", read_only=True)
    overwrite: bool = param(False, "replace an existing output folder, if it is a bag this recorder wrote",
                            read_only=True)
    custom_data: tuple[str, ...] = param((), "KEY=VALUE pairs stored in metadata.yaml's custom_data", read_only=True)
    log_sim_time: bool = param(False, "log messages at their simulated time (/clock, header stamps), not at "
                               "wall-clock receipt", read_only=True)
    compression: str = param("none", "MCAP chunk compression: none or zstd", read_only=True, choices=("none", "zstd"))

    def validate(self) -> None:
        if not self.output:
            raise ValueError("parameter 'output' is required: --ros-args -p output:=<bag folder>")
        bad = [c for c in self.custom_data if "=" not in c or not c.split("=", 1)[0]]
        if bad:
            raise ValueError(f"custom_data entries must be KEY=VALUE, got {bad[0]!r}")


class BagRecorder(Node):
    """Subscribes raw to the topics to record and writes what arrives into a :class:`BagWriter`."""

    def __init__(self, **kwargs):
        super().__init__(RECORDER_NODE, **kwargs)
        try:
            p = declare(self, RecorderParams)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        output, topics, overwrite, compression = p.output, p.topics, p.overwrite, p.compression
        custom_data = dict(c.split("=", 1) for c in p.custom_data)
        custom_data[TIME_BASIS_KEY] = SIM_TIME if p.log_sim_time else RECEIVE_TIME
        self._sim_time = SimLogTime() if p.log_sim_time else None
        self._stamped: dict[str, bool] = {}  # topic -> its type starts with a std_msgs/Header
        self._only = frozenset(topics or ())
        self._types: dict[str, str] = {}  # subscribed topic -> type
        self._skipped: set[str] = set()  # topics reported unrecordable once
        self.received = 0
        self.failure = ""   # why the bag can no longer be written (node_runtime stops the node)
        self._last_status: bytes | None = None  # the last /arm_status, for custom_data's run_status
        self._depths: dict[str, int | None] = {}  # subscribed topic -> its queue depth (None: keep all)
        self._drained: dict[str, int] | None = None  # topic -> messages taken since the drain began
        # (topic, receive time or None on simulated time, data) not yet written, in arrival order;
        # one list for the node's life, taken in place, as the subscriptions' callbacks hold it.
        self._pending: list[tuple[str, int | None, bytes]] = []
        self._in_bag: set[str] = set()   # topics added to the bag
        self._lean = True   # no failure and no drain: a message of a topic in the bag needs only appending
        for topic, (type_name, qos) in GRAPH_TOPICS.items():
            if self._wanted(topic):
                # A latched topic's one message must not be pushed out of a one-deep queue by others.
                qos = LATCHED_READER_QOS if qos == LATCHED_QOS else qos
                self._subscribe(topic, type_name, message_class(type_name), qos_profile(qos))
        # Last, so that a failure above leaves no half-made bag folder behind.
        try:
            self._writer = BagWriter(output, overwrite=overwrite, custom_data=custom_data,
                                     compression=compression)
        except BagExistsError as e:
            raise StartupError(f"{e}; pass -p overwrite:=true to replace it") from None
        except (BagError, OSError) as e:
            raise StartupError(f"cannot create bag {output}: {e}") from None
        self.create_timer(GRAPH_POLL_S, self._poll_graph)
        self.create_timer(SYNC_PERIOD_S, self._sync)
        self.get_logger().info(f"recording to {self._writer.folder}")

    def _wanted(self, topic: str) -> bool:
        return not self._only or topic in self._only

    def _subscribe(self, topic: str, type_name: str, msg_class: type, qos: QoSProfile) -> None:
        self.create_subscription(msg_class, topic, self._taker(topic), qos, raw=True)
        self._types[topic] = type_name
        self._depths[topic] = qos.depth if qos.history == HistoryPolicy.KEEP_LAST else None
        if self._sim_time is not None:
            self._stamped[topic] = starts_with_header(message_definition(type_name))

    @contextmanager
    def _stop_on_write_failure(self):
        """A bag that can no longer be written (a full disk: :class:`~arm_graph.bag.DiskFullError`)
        has been closed as it stands by its writer; the recorder stops, saying so in one line
        (:mod:`arm_interfaces.node_runtime` prints ``failure``, exit code 1)."""
        try:
            yield
        except BagWriteError as e:
            self.failure = str(e)
            self._lean = False

    def _taker(self, topic: str):
        """``topic``'s subscription callback. Most messages only need appending: that is all it
        does for them, with names bound once; the rest (a topic's first message, /arm_status,
        a failed bag, the drain) take :meth:`_on_message`."""
        if topic == ARM_STATUS:
            return lambda data: self._on_message(topic, data)
        pending, in_bag, slow = self._pending, self._in_bag, self._on_message
        append, time_ns = pending.append, time.time_ns

        def take(data: bytes) -> None:
            if self._lean and topic in in_bag:
                append((topic, time_ns(), data))
                self.received += 1
                if len(pending) >= BATCH_MAX:
                    self._write_full()
            else:
                slow(topic, data)

        def take_on_sim_time(data: bytes) -> None:
            if self._lean and topic in in_bag:
                append((topic, None, data))
                self.received += 1
                if len(pending) >= BATCH_MAX:
                    self._write_full()
            else:
                slow(topic, data)
        return take if self._sim_time is None else take_on_sim_time

    def _write_full(self) -> None:
        with self._stop_on_write_failure():
            self._write_pending()

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.failure:
            return
        received_ns = time.time_ns() if self._sim_time is None else None
        if topic not in self._in_bag:
            with self._stop_on_write_failure():
                self._add_to_bag(topic, self._types[topic], self.get_publishers_info_by_topic(topic))
            if self.failure:
                return
        pending = self._pending
        pending.append((topic, received_ns, data))
        if len(pending) >= BATCH_MAX:
            self._write_full()
        if self._drained is not None:
            n = self._drained[topic] = self._drained.get(topic, 0) + 1
            depth = self._depths.get(topic)
            if depth is not None and n > depth:
                return   # published after the stop (see DRAIN_IDLE_S): it does not keep the drain going
        self.received += 1
        if topic == ARM_STATUS:
            self._last_status = data

    def _write_pending(self) -> None:
        pending = self._pending
        if not pending:
            return
        batch = pending[:]
        pending.clear()
        if self._sim_time is not None:
            log_time, stamped = self._sim_time.log_time, self._stamped
            batch = [(topic, log_time(topic, data, stamped[topic]), data) for topic, _, data in batch]
        self._writer.write_many(batch)

    def _sync(self) -> None:
        if self.failure:
            return
        with self._stop_on_write_failure():
            self._write_pending()
            self._writer.sync()

    def _add_to_bag(self, topic: str, type_name: str, publishers: list) -> None:
        # A topic enters the bag once its publishers are known, so that the bag
        # stores the QoS they actually offer (as rosbag2 does).
        offers = [offered_qos(p.qos_profile) for p in publishers]
        if not offers:
            # Only a graph topic can get here (its publisher left before it was
            # seen): store what the graph table says its publishers offer.
            offers = [OfferedQos.from_table(GRAPH_TOPICS[topic][1])]
        self._write_pending()   # the messages before it first: the same order as writing each on arrival
        self._writer.add_topic(TopicSpec.for_type(topic, type_name, offers))
        self._in_bag.add(topic)
        self.get_logger().info(f"recording {topic} ({type_name})")

    def _poll_graph(self) -> None:
        if self.failure:
            return
        for topic, types in self.get_topic_names_and_types():
            if self._writer.has_topic(topic) or topic in self._skipped or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if topic in self._types:  # subscribed at start; its publishers just appeared
                with self._stop_on_write_failure():
                    self._add_to_bag(topic, self._types[topic], publishers)
                if self.failure:
                    return
                continue
            if len(types) != 1:
                self._skip(topic, f"it carries several types {types}")
                continue
            try:
                msg_class = message_class(types[0])
                with self._stop_on_write_failure():
                    self._add_to_bag(topic, types[0], publishers)
            except (BagError, ImportError, AttributeError, ValueError) as e:
                self._skip(topic, f"cannot record type {types[0]}: {e}")
                continue
            self._subscribe(topic, types[0], msg_class,
                            request_matching([p.qos_profile for p in publishers]))

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not recording {topic}: {why}")

    def finish(self) -> None:
        """Drain what DDS still holds for us, then finish the bag (MCAP summary, then metadata.yaml)."""
        try:
            self._drain()
            status = self._run_status()
            if status is not None:
                self._writer.custom_data[RUN_STATUS_KEY] = status
        finally:
            with self._stop_on_write_failure():
                self._write_pending()
                self._writer.close()
        if self.failure:
            return
        self.get_logger().info(
            f"wrote {self._writer.message_count} messages to {self._writer.folder}")

    def _run_status(self) -> str | None:
        """The simulator's status message in the last /arm_status recorded (None: none)."""
        if self._last_status is None:
            return None
        try:
            msg = deserialize_message(self._last_status, DiagnosticArray)
        except Exception:   # not ours to judge: a foreign publisher's bytes; the bag has them as they came
            return None
        return next((st.message for st in reversed(msg.status) if st.name == SIM_NODE), None)

    def _drain(self) -> None:
        # Messages published before the stop request may still be queued in DDS;
        # take them until the stream has been quiet for DRAIN_IDLE_S. A short
        # timeout returns as soon as work is ready, so this drains as fast as
        # timeout 0 without spinning the CPU. A private executor, because the
        # process's spin loop has already let go of this node.
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        self._drained = {}
        self._lean = False   # each message counted by topic (DRAIN_IDLE_S)
        last_seen, quiet_since = self.received, time.monotonic()
        give_up = quiet_since + DRAIN_MAX_S
        try:
            while time.monotonic() - quiet_since < DRAIN_IDLE_S and time.monotonic() < give_up:
                executor.spin_once(timeout_sec=0.01)
                if self.received != last_seen:
                    last_seen, quiet_since = self.received, time.monotonic()
        except ExternalShutdownException:
            pass
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=0)
        live = sorted(t for t, n in self._drained.items() if self._depths.get(t) is not None and n > self._depths[t])
        if live or time.monotonic() >= give_up:
            self.get_logger().warning(
                f"closing the bag while messages still arrive on {', '.join(live) or 'its topics'}, more "
                f"than their queues held when the run ended (another publisher on this domain?)")


def main(args: list[str] | None = None) -> int:
    return run(lambda: [BagRecorder()], args)


if __name__ == "__main__":
    sys.exit(main())
