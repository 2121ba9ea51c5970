"""What ``arm_bag_play`` publishes and when: a bag's recorded wire bytes on a schedule, no ROS.

The bag is read raw (the MCAP message records, never decoded and re-encoded),
so a played message is byte for byte what DDS carried when it was recorded.
Each topic keeps its recorded type and the QoS its publishers offered
(``offered_qos_profiles`` of the channel, e.g. ``/robot_description``
transient local). The schedule is the recorded log times relative to the first
message of the window; the player scales it by its rate.

The node that publishes it is :mod:`arm_graph.bag_play_node`.
"""
from __future__ import annotations

import math
import os
import struct
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import make_reader

from arm_interfaces.topics import CLOCK
from .bag import READ_ERRORS, BagError, _first_line, _TYPE_NAME as _TYPE, mcap_file, read_metadata, repair_hint


@dataclass(frozen=True)
class PlayQos:
    """The QoS a played topic is published with, from what its recorded publishers offered."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 1000

    @classmethod
    def from_offers(cls, text: str) -> PlayQos:
        """One profile for all recorded offers: reliable (transient local) only if every
        offer was, as rosbag2 adapts it, so that every subscriber the original
        publishers matched also matches the player. Offers that are not profiles are
        ignored; a depth is kept within 1 .. :data:`MAX_DEPTH`."""
        try:
            offers = yaml.safe_load(text or "") or []
        except yaml.YAMLError:
            offers = []
        offers = [o for o in offers if isinstance(o, dict)] if isinstance(offers, list) else []
        if not offers:
            return cls()
        reliable = all(o.get("reliability") == "reliable" for o in offers)
        latched = all(o.get("durability") == "transient_local" for o in offers)
        depths = [_depth(o.get("depth")) for o in offers]
        return cls(reliability="reliable" if reliable else "best_effort",
                   durability="transient_local" if latched else "volatile",
                   history="keep_last", depth=min(max(max(depths), 1), MAX_DEPTH))


# A bag's offered QoS is data like any other: a depth of 10**12 would have DDS reserve that
# many samples. The graph's own topics keep 1000 (arm_interfaces.topics).
MAX_DEPTH = 10_000


def _depth(value) -> int:
    return value if isinstance(value, int) and not isinstance(value, bool) else 0


@dataclass(frozen=True)
class PlayTopic:
    name: str
    type: str
    qos: PlayQos


@dataclass(frozen=True)
class Recorded:
    """One message to publish ``offset_ns`` (recorded time) after the start of the window.

    ``clock_ns``: when the player synthesizes ``/clock`` (the bag has none), the
    recorded header stamp this message advances the clock to; None otherwise.
    """

    offset_ns: int
    topic: str
    data: bytes
    clock_ns: int | None = None


@dataclass
class Playback:
    """The topics and messages of one pass over a bag's window."""

    bag: Path
    topics: dict[str, PlayTopic]
    messages: list[Recorded] = field(default_factory=list)
    # Recorded log time (ns since epoch) of the window's start and its length.
    start_ns: int = 0
    duration_ns: int = 0
    # True when /clock is made from header stamps (the bag holds no /clock).
    synthesized_clock: bool = False
    # Topics of the bag left out, and why (no ROS 2 CDR channel, a type that cannot be published).
    skipped: dict[str, str] = field(default_factory=dict)

    def drop(self, topic: str, why: str) -> None:
        """Leave ``topic`` out (its messages too), saying why in :attr:`skipped`."""
        self.topics.pop(topic, None)
        self.messages = [m for m in self.messages if m.topic != topic]
        self.skipped[topic] = why


def header_stamp_ns(data: bytes) -> int | None:
    """The ``header.stamp`` of a CDR message whose first field is a ``std_msgs/Header``
    (time in ns), read from the bytes; None for data too short to hold one."""
    if len(data) < 12:
        return None
    # Encapsulation: byte 1 is 0x01 for CDR little endian, 0x00 for big endian.
    endian = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(endian + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec


def _has_header(definition: str) -> bool:
    for line in definition.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return line.split()[:2] in (["std_msgs/Header", "header"], ["Header", "header"])
    return False


def open_bag(path: str | os.PathLike) -> Path:
    """The MCAP file of a complete bag; BagError (one line) for anything unreadable.

    A folder must hold ``metadata.yaml``: a recording that did not finish is
    refused with the advice to run ``arm_bag_repair`` on it.
    """
    path = Path(path)
    if path.is_dir():
        read_metadata(path)  # BagError naming arm_bag_repair when it is missing
    return mcap_file(path)


def load_playback(path: str | os.PathLike, topics: list[str] | None = None, start: float = 0.0,
                  duration: float | None = None, clock: bool = True) -> Playback:
    """The messages of bag ``path`` to play: on ``topics`` (None: every topic), recorded
    ``start`` s after the bag's first message, for ``duration`` s (None: to the end).

    Transient-local (latched) topics keep the last messages recorded before the
    window (as many as their recorded history depth), published at its start, as
    their publisher would still offer them to a late subscriber.
    With ``clock``, ``/clock`` is played even when ``topics`` leaves it out; a bag
    without ``/clock`` gets one made from the header stamps of the played messages.
    """
    if not (math.isfinite(start) and start >= 0) or (duration is not None and not (math.isfinite(duration)
                                                                                       and duration > 0)):
        raise ValueError("--start must be a finite number >= 0 and --duration a finite number > 0")
    mcap_path = open_bag(path)
    try:
        with open(mcap_path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise BagError(f"{mcap_path}: the MCAP file has no summary; {repair_hint(mcap_path)}")
            all_topics = {}
            headers = {}
            skipped = {}
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is None or channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
                    skipped[channel.topic] = (f"{channel.message_encoding!r} messages"
                                              + (f" of {schema.encoding!r} schema {schema.name!r}" if schema else
                                                 " without schema") + ", not ROS 2 CDR")
                    continue
                if not _TYPE.match(schema.name):
                    skipped[channel.topic] = f"{schema.name!r} is not a ROS 2 message type name"
                    continue
                all_topics[channel.topic] = PlayTopic(channel.topic, schema.name, PlayQos.from_offers(
                    channel.metadata.get("offered_qos_profiles", "")))
                headers[channel.topic] = _has_header(schema.data.decode(errors="replace"))
            unknown = sorted(set(topics or ()) - set(all_topics) - set(skipped))
            if unknown:
                raise ValueError(f"{path} has no topic {', '.join(unknown)}; it holds {', '.join(sorted(all_topics))}")
            wanted = set(all_topics) if topics is None else set(topics) - set(skipped)
            if clock and CLOCK in all_topics:
                wanted.add(CLOCK)
            elif not clock and topics is None:
                wanted.discard(CLOCK)
            raw = [(m.log_time, c.topic, bytes(m.data))
                   for _, c, m in reader.iter_messages(topics=sorted(wanted), log_time_order=True)]
            # --start counts from the bag's first message, whichever topics are played.
            bag_start = summary.statistics.message_start_time if summary.statistics else None
    except READ_ERRORS as e:
        raise BagError(f"{mcap_path}: cannot read as a complete MCAP file ({_first_line(e)}); "
                       f"{repair_hint(mcap_path)}") from None
    selected = {t: all_topics[t] for t in sorted(wanted)}
    play = Playback(bag=Path(path), topics=selected,
                    skipped={t: why for t, why in skipped.items() if topics is None or t in topics})
    if not raw:
        return play
    first = (raw[0][0] if bag_start is None else min(bag_start, raw[0][0])) + int(round(start * 1e9))
    last = None if duration is None else first + int(round(duration * 1e9))
    latched_before: dict[str, deque] = {}
    window = []
    for log_time, topic, data in raw:
        if log_time < first:
            if selected[topic].qos.durability == "transient_local":
                latched_before.setdefault(topic, deque(maxlen=selected[topic].qos.depth)).append(
                    (log_time, topic, data))
            continue
        if last is not None and log_time >= last:
            break
        window.append((log_time, topic, data))
    window = sorted(m for kept in latched_before.values() for m in kept) + window
    if not window:
        return play
    play.start_ns = first
    play.duration_ns = (window[-1][0] if last is None else last) - first
    play.synthesized_clock = clock and CLOCK not in all_topics
    last_clock = None
    for log_time, topic, data in window:
        clock_ns = None
        if play.synthesized_clock and headers.get(topic):
            stamp = header_stamp_ns(data)
            if stamp is not None and (last_clock is None or stamp > last_clock):
                clock_ns = last_clock = stamp
        play.messages.append(Recorded(max(log_time - first, 0), topic, data, clock_ns))
    return play
