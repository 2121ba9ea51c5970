"""``arm_bag_play``: publish a recorded bag on its recorded topics, as ``ros2 bag play`` would.

``ros2 bag play`` needs a full ROS install (rosbag2 is not on PyPI); this
player needs only rclpy. It publishes the recorded wire bytes (raw: nothing is
decoded or re-encoded) with the recorded types and the QoS the recorded
publishers offered (``/robot_description`` latched), on the recorded timing
divided by ``--rate``. With ``--clock`` (the default) ``/clock`` is played
too, so that nodes with ``use_sim_time`` follow the recorded simulated time;
a bag without ``/clock`` gets one from the header stamps of its messages.

It runs on the shell's ``ROS_DOMAIN_ID``. ``--wait-for N`` holds the first
message until the topics named with ``--topics`` have N subscribers each (then
for as long as it takes), or, without ``--topics``, every played topic
(``/clock`` too) for at most ``--wait-timeout`` seconds (default 10); the
waiting line names the topics still lacking subscribers. SIGINT (Ctrl-C), SIGTERM
and SIGHUP stop it cleanly. A bag it cannot read is refused with one line and
exit code 2 (a recording that did not finish: run ``arm_bag_repair`` on it).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .bag import BagError, check_not_live
from .playback import Playback, load_playback

PROG = "arm_bag_play"
# Longest sleep between checks of the stop flag and progress updates.
TICK_S = 0.05
# After --wait-for is met: a writer counts a subscriber as matched before that
# subscriber has matched the writer, and a volatile subscriber drops what comes
# before; the first messages would be lost without this settle time.
SETTLE_S = 0.5
# --wait-for on every played topic: some (/clock, /rosout) may have no subscriber at all.
WAIT_ALL_TIMEOUT_S = 10.0
# --start and --duration become nanoseconds of log time (int64): about 31 years is far beyond
# any bag and far below the 292 years int64 holds.
MAX_WINDOW_S = 1e9


def _folder(bag: str) -> Path:
    return Path(bag) if Path(bag).is_dir() else Path(bag).parent


def drop_unpublishable(play: Playback) -> None:
    """Leave out the topics whose type has no Python module here (rclpy publishes only the
    types it can import), saying which in ``play.skipped``."""
    from arm_interfaces.ros_qos import message_class

    for topic in list(play.topics.values()):
        try:
            message_class(topic.type)
        except ImportError as e:
            play.drop(topic.name, str(e))


class Progress:
    """One line, rewritten in place, on a terminal only."""

    def __init__(self, stream, total_s: float, rate: float):
        self.stream, self.total_s, self.rate = stream, total_s, rate
        self.enabled = stream.isatty()
        self._last = 0.0

    def show(self, recorded_s: float, sent: int, force: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (not force and now - self._last < 0.1):
            return
        self._last = now
        self.stream.write(f"\r{PROG}: {recorded_s:7.2f} / {self.total_s:.2f} s (x{self.rate:g}), "
                          f"{sent} messages\033[K")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


class Player:
    """Publishers for a :class:`Playback` on one rclpy node, and the timed loop that feeds them."""

    def __init__(self, node, play: Playback):
        from rosgraph_msgs.msg import Clock

        from arm_interfaces.ros_qos import message_class, qos_profile

        self.node, self.play = node, play
        self.publishers = {}
        for topic in play.topics.values():
            self.publishers[topic.name] = node.create_publisher(
                message_class(topic.type), topic.name, qos_profile(topic.qos))
        self._clock_pub = None
        if play.synthesized_clock:
            from arm_interfaces.topics import CLOCK, DATA_QOS

            self._clock_pub = node.create_publisher(Clock, CLOCK, qos_profile(DATA_QOS))
            self._clock = Clock
        self.sent = 0

    def waited_publishers(self, topics: list[str] | None) -> dict:
        """topic -> publisher of the topics ``--wait-for`` waits on: ``topics``, else every played one."""
        pubs = dict(self.publishers)
        if self._clock_pub is not None:
            pubs[self._clock_pub.topic_name] = self._clock_pub
        return pubs if topics is None else {t: pubs[t] for t in topics if t in pubs}

    def lacking(self, pubs: dict, count: int) -> list[str]:
        """The topics of ``pubs`` with fewer than ``count`` subscribers, sorted."""
        return sorted(t for t, p in pubs.items() if p.get_subscription_count() < count)

    def wait_for_subscribers(self, count: int, stop, topics: list[str] | None = None,
                             timeout: float | None = None, say=lambda line: None) -> list[str]:
        """Until each of ``topics`` (None: every played topic) has ``count`` subscribers, or
        ``timeout`` s (None: no limit) have passed; the topics still lacking them ([] when
        met), after a settle time. ``say`` gets a line each time that list changes."""
        pubs = self.waited_publishers(topics)
        deadline = None if timeout is None else time.monotonic() + timeout
        said = None
        while not stop():
            missing = self.lacking(pubs, count)
            if missing != said:
                if missing:
                    say(f"waiting for {count} subscriber(s) on {', '.join(missing)}")
                said = missing
            if not missing or (deadline is not None and time.monotonic() > deadline):
                end = time.monotonic() + SETTLE_S
                while not stop() and time.monotonic() < end:
                    time.sleep(TICK_S)
                return missing
            time.sleep(TICK_S)
        return self.lacking(pubs, count)

    def play_once(self, rate: float, stop, progress: Progress) -> bool:
        """One pass over the window at ``rate`` x recorded speed; False if stopped."""
        t0 = time.monotonic()
        for m in self.play.messages:
            due = t0 + m.offset_ns / 1e9 / rate
            while True:
                if stop():
                    return False
                remaining = due - time.monotonic()
                if remaining <= 0:
                    break
                progress.show((time.monotonic() - t0) * rate, self.sent)
                time.sleep(min(remaining, TICK_S))
            if m.clock_ns is not None:
                msg = self._clock()
                msg.clock.sec, msg.clock.nanosec = divmod(m.clock_ns, 1_000_000_000)
                self._clock_pub.publish(msg)
            # bytes: rclpy publishes them as they are (publish_raw), no serialization.
            self.publishers[m.topic].publish(m.data)
            self.sent += 1
        progress.show(self.play.duration_ns / 1e9, self.sent, force=True)
        return True


PLAY_EXAMPLES = """examples:
  arm_bag_play bags/demo                                   # as recorded, with /clock
  arm_bag_play bags/demo --rate 0.1 --start 2.3 --duration 1.0
  arm_bag_play bags/demo --topics /joint_states --wait-for 1   # once a subscriber of /joint_states is there
  arm_bag_play bags/demo --loop --no-clock                 # again and again; Ctrl-C stops
"""


def parse_args(argv):
    ap = argparse.ArgumentParser(prog=PROG, description="Publish a recorded bag on its recorded topics "
                                 "(wire bytes, recorded QoS and timing), as ros2 bag play would.",
                                 epilog=PLAY_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag folder (or its .mcap file)")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed, multiple of the recorded (default 1)")
    ap.add_argument("--start", type=float, default=0.0, metavar="S",
                    help="start S seconds after the bag's first message (default 0)")
    ap.add_argument("--duration", type=float, default=None, metavar="D", help="play D seconds of the bag")
    ap.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics")
    ap.add_argument("--loop", action="store_true", help="play again and again until interrupted")
    ap.add_argument("--clock", action=argparse.BooleanOptionalAction, default=True,
                    help="also publish /clock, the recorded simulated time (default on)")
    ap.add_argument("--wait", action="store_true",
                    help="if the bag is being recorded, wait until the recording ends, then play it")
    ap.add_argument("--wait-for", type=int, default=0, metavar="N",
                    help="hold the first message until the --topics named have N subscribers each, or "
                         "without --topics every played topic (/clock too) for at most --wait-timeout s "
                         "(then 0.5 s for them to finish matching)")
    ap.add_argument("--wait-timeout", type=float, default=None, metavar="S",
                    help="play after S seconds of --wait-for even if some topic still lacks subscribers "
                         f"(default {WAIT_ALL_TIMEOUT_S:g} s without --topics, no limit with --topics)")
    args = ap.parse_args(argv)
    if not (args.rate > 0 and args.rate < float("inf")):
        ap.error("--rate must be positive")
    if not (0 <= args.start <= MAX_WINDOW_S):
        ap.error(f"--start must be a finite number of seconds >= 0 (at most {MAX_WINDOW_S:g})")
    if args.duration is not None and not (0 < args.duration <= MAX_WINDOW_S):
        ap.error(f"--duration must be a finite positive number of seconds (at most {MAX_WINDOW_S:g})")
    if args.wait_for < 0:
        ap.error("--wait-for must be >= 0")
    if args.wait_timeout is not None and not (args.wait_timeout >= 0 and args.wait_timeout < float("inf")):
        ap.error("--wait-timeout must be >= 0")
    return args


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if args.wait:
            check_not_live(_folder(args.bag), wait=True)
        play = load_playback(args.bag, args.topics, args.start, args.duration, args.clock)
    except (BagError, ValueError, OSError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    drop_unpublishable(play)
    for topic, why in sorted(play.skipped.items()):
        print(f"{PROG}: skipping {topic}: {why}", file=sys.stderr)
    if not play.messages:
        print(f"{PROG}: error: {args.bag}: no message in the window asked for", file=sys.stderr)
        return 2

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from arm_interfaces.node_runtime import StopFlag

    rclpy.init(args=["--ros-args"], signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    stop.install()
    node = rclpy.create_node("arm_bag_play", start_parameter_services=False)
    try:
        player = Player(node, play)
        print(f"{PROG}: {len(play.messages)} messages on {len(play.topics)} topics, "
              f"{play.duration_ns / 1e9:.3f} s at x{args.rate:g}"
              + (", /clock from header stamps" if play.synthesized_clock else ""), file=sys.stderr, flush=True)
        if args.wait_for:
            timeout = args.wait_timeout
            if timeout is None and args.topics is None:
                timeout = WAIT_ALL_TIMEOUT_S
            missing = player.wait_for_subscribers(
                args.wait_for, lambda: bool(stop), args.topics, timeout,
                say=lambda line: print(f"{PROG}: {line}", file=sys.stderr, flush=True))
            if missing and not stop:
                print(f"{PROG}: playing after {timeout:g} s without {args.wait_for} subscriber(s) on "
                      f"{', '.join(missing)}", file=sys.stderr, flush=True)
        progress = Progress(sys.stderr, play.duration_ns / 1e9, args.rate)
        while not stop:
            if not player.play_once(args.rate, lambda: bool(stop), progress) or not args.loop:
                break
        progress.done()
        # Give reliable subscribers the time to take the last messages before the writers go.
        deadline = time.monotonic() + 2.0
        while not stop and time.monotonic() < deadline and not all(
                p.wait_for_all_acked(rclpy.duration.Duration(seconds=0.1)) for p in player.publishers.values()):
            pass
        print(f"{PROG}: {'stopped by ' + stop.signal_name + ', ' if stop else ''}published {player.sent} messages",
              file=sys.stderr, flush=True)
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
