"""The launcher's live progress line: sample k of N and steps/s, on a terminal only.

A hidden node (``_arm_launch_progress``: ``ros2 node list`` shows it only with
``--all``) subscribes best effort to the simulator's per-sample topics, so it
never holds the reliable simulator back, and redraws one line in place from
the stamps of ``/joint_states``. The launcher counts it among the subscribers
sample 0 waits for (a short run would otherwise be over before discovery has
matched it); after sample 0 the simulator waits for no subscriber. Output of the nodes
relayed by the launcher goes through :meth:`ProgressLine.println`, which
clears the line, prints, and draws it again.
"""
from __future__ import annotations

import os
import threading
import time

NODE_NAME = "_arm_launch_progress"
REDRAW_S = 0.1


class ProgressLine:
    """One line rewritten in place on ``stream`` when it is a terminal; plain printing otherwise."""

    def __init__(self, stream, total_steps: int, enabled: bool | None = None):
        self.stream = stream
        self.total = total_steps
        self.enabled = stream.isatty() if enabled is None else enabled
        self._lock = threading.Lock()
        self._text = ""
        self._start: tuple[float, int] | None = None
        self._last_draw = 0.0

    def sample(self, k: int) -> None:
        """Sample ``k`` was published; redraw at most every REDRAW_S."""
        now = time.monotonic()
        if self._start is None:
            self._start = (now, k)
        t0, k0 = self._start
        rate = (k - k0) / (now - t0) if now > t0 else 0.0
        with self._lock:
            self._text = f"sample {k} of {self.total}, {rate:.0f} steps/s"
            if self.enabled and (now - self._last_draw >= REDRAW_S or k >= self.total):
                self._last_draw = now
                self._draw()

    def _draw(self) -> None:
        self.stream.write(f"\r{self._text}\033[K")
        self.stream.flush()

    def println(self, line: str) -> None:
        with self._lock:
            if self.enabled and self._text:
                self.stream.write("\r\033[K")
            self.stream.write(line + "\n")
            if self.enabled and self._text:
                self._draw()
            self.stream.flush()

    def close(self) -> None:
        with self._lock:
            if self.enabled and self._text:
                self._draw()
                self.stream.write("\n")
                self.stream.flush()
            self._text = ""


class SampleMonitor:
    """Feeds a :class:`ProgressLine` from ``/joint_states`` on the graph's domain, in a thread."""

    def __init__(self, env: dict, period: float, line: ProgressLine):
        self.env, self.period, self.line = env, period, line
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> SampleMonitor:
        self._thread.start()
        return self

    def _run(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from arm_interfaces import topics

        # rclpy reads the discovery settings from the process environment at init.
        for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS"):
            if key in self.env:
                os.environ[key] = self.env[key]
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=int(self.env["ROS_DOMAIN_ID"]))
        node = rclpy.create_node(NODE_NAME, context=ctx, start_parameter_services=False)
        period_ns = int(round(self.period * 1e9))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        node.create_subscription(JointState, topics.JOINT_STATES, lambda m: self.line.sample(
            round((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) / period_ns)), qos)
        # Subscribed only to be counted: the simulator waits for the less-subscribed of the two
        # (raw, volatile: the latched reference itself is neither wanted nor parsed).
        node.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, lambda m: None, qos, raw=True)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        try:
            while not self._stop.is_set():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=0)
            node.destroy_node()
            rclpy.shutdown(context=ctx)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.line.close()
