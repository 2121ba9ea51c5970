"""The recorder's log times on simulated time (``ros2 bag record --use-sim-time``), without rclpy.

In lockstep the simulator publishes ``/clock`` at t_k = k T and then the
sample's messages, each stamped t_k in its ``std_msgs/Header``; the
controllers, the supervisor and the controllers' status topics stamp what they
send for sample k with the same t_k. :class:`SimLogTime` gives each received
message the simulated time it belongs to:

- ``/clock``: its own value, which also advances the recorder's clock;
- a message whose first field is a ``std_msgs/Header``: its header stamp, as
  long as it is no more than :data:`MAX_LEAD_NS` ahead of the last ``/clock``
  (the recorder's executor may take a sample's messages before that sample's
  ``/clock``: different writers, no order between them; under load a rare topic
  such as ``/arm_status`` comes more than a hundred samples ahead of the
  ``/clock`` backlog);
- anything else (``/parameter_events``, ``/rosout``, ``/robot_description``,
  a stamp from another clock): the last ``/clock`` received (0 before any).

So the log times of a lockstep bag step by exactly T whatever the order the
messages arrived in, and Foxglove, PlotJuggler and ``arm_bag_play`` see the
run's own timeline.
"""
from __future__ import annotations

from arm_interfaces.topics import CLOCK
# The player's readers of a CDR message's leading Header stamp and of a definition's first field.
from .playback import _has_header as starts_with_header, header_stamp_ns  # noqa: F401 (starts_with_header: re-exported for the recorder)

# How far a header stamp may run ahead of the last /clock and still be taken as simulated time: the
# longest run (arm_sim's duration is at most 3600 s), so that no lag of the recorder's /clock can
# lose a stamp, while another clock's (seconds since 1970) is still not taken. It was 1 s, and a
# loaded recorder logged the final /arm_status of a 3.6 s run at 1.86 s and 2.42 s (docs/decisions.md).
MAX_LEAD_NS = 3_600 * 1_000_000_000
# custom_data key and values that say which time a bag's log times are.
TIME_BASIS_KEY = "time_basis"
SIM_TIME = "sim_time"
RECEIVE_TIME = "receive_time"


class SimLogTime:
    """The simulated time (ns) at which each received message is logged."""

    def __init__(self):
        self.now_ns = 0

    def log_time(self, topic: str, data: bytes, stamped: bool) -> int:
        """Log time of ``data`` received on ``topic`` (``stamped``: its type starts with a Header)."""
        if topic == CLOCK:
            t = header_stamp_ns(data)   # rosgraph_msgs/Clock: its one field is a builtin Time
            if t is None:
                return self.now_ns
            self.now_ns = max(self.now_ns, t)
            return t
        if stamped:
            t = header_stamp_ns(data)
            if t is not None and 0 <= t <= self.now_ns + MAX_LEAD_NS:
                return t
        return self.now_ns
