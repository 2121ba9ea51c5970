"""Helpers for tests that run real nodes over DDS.

Every test gets its own ROS_DOMAIN_ID and localhost-only discovery, so tests
(and parallel test runs on the same machine) never hear each other.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time

import rclpy

from arm_graph.launcher import claim_domain
from rclpy.executors import SingleThreadedExecutor

def sample_at_rest(k: int, period_ns: int = 10_000_000):
    """(JointState, JointTrajectory) of sample k, serialized as the simulator writes them, for a controller fed by
    hand: the arm at rest at (0, 0.8, 0.6), the reference (0.1, 0.8, 0.6) at k and k+1 (the nodes
    follow the same on the latched :func:`reference_at_rest`)."""
    import numpy as np

    from arm_interfaces.messages import encode_sample
    from arm_interfaces.signals import Observation, ReferencePoint
    from stanford_arm_sim.dh import ARM_JOINTS

    ref = ReferencePoint(np.array([0.1, 0.8, 0.6]), np.zeros(3), np.zeros(3))
    obs = Observation(k=k, t=k * period_ns * 1e-9, position=np.array([0.0, 0.8, 0.6]), velocity=np.zeros(3),
                      effort=np.zeros(3), reference=ref, reference_next=ref, power=True, load=False)
    state, reference, _, _ = encode_sample(ARM_JOINTS, obs, period_ns)
    return state, reference


def reference_at_rest(period_ns: int = 10_000_000, samples: int = 100):
    """The latched /reference/trajectory that goes with :func:`sample_at_rest`: (0.1, 0.8, 0.6) at
    rest, ``samples`` points."""
    import numpy as np

    from arm_interfaces.messages import trajectory_msg
    from stanford_arm_sim.dh import ARM_JOINTS

    rows = np.tile([0.1, 0.8, 0.6], (samples, 1))
    return trajectory_msg(ARM_JOINTS, period_ns, rows, np.zeros_like(rows), np.zeros_like(rows))


def pid_controller(domain: int) -> "NodeProcess":
    """``/joint_1_controller`` running pid, on ``domain``."""
    return NodeProcess("nn_controllers.controller_node",
                       ["-r", "__node:=joint_1_controller", "-p", "joint:=joint_1", "-p", "controller:=pid"],
                       ros_env(domain))


def fresh_domain() -> int:
    """A domain this test process holds exclusively (see :func:`arm_graph.launcher.claim_domain`)."""
    return claim_domain()


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return env


class NodeProcess:
    """A node started as ``python -m module --ros-args ...``; output captured."""

    def __init__(self, module: str, ros_args, env: dict):
        self.proc = subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.output = ""

    def wait(self, timeout: float) -> int:
        out, _ = self.proc.communicate(timeout=timeout)
        self.output += out
        return self.proc.returncode

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.wait(5)
            raise AssertionError(f"node did not stop on {sig!r}:\n{self.output}")


@contextlib.contextmanager
def node_processes():
    """Collects NodeProcess objects and kills any still running at the end of the test."""
    procs: list[NodeProcess] = []
    try:
        yield procs
    finally:
        for p in procs:
            if p.proc.poll() is None:
                p.proc.kill()
                p.proc.communicate()


@contextlib.contextmanager
def probe_node(domain: int, name: str = "test_probe"):
    """An rclpy node in this test process on ``domain`` (its own context), with an executor."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node(name, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.shutdown(timeout_sec=0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def spin_until(ex, predicate, timeout: float, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        ex.spin_once(timeout_sec=0.05)


def call_service(ex, client, request, timeout: float = 60.0, resend_after: float = 5.0):
    """The response to ``request``, sent once the service is ready and sent again every
    ``resend_after`` s until an answer to any of the copies arrives. Under load a response can
    be lost while the server is still matching the client's response reader (the service looks
    ready to the client before the server has matched it back); only idempotent requests
    (parameter sets and gets) may be sent this way."""
    deadline = time.monotonic() + timeout
    spin_until(ex, client.service_is_ready, timeout, f"service {client.srv_name}")
    futures = []
    while True:
        futures.append(client.call_async(request))
        resend_at = min(deadline, time.monotonic() + resend_after)
        while time.monotonic() < resend_at:
            for f in futures:
                if f.done():
                    return f.result()
            ex.spin_once(timeout_sec=0.05)
        if time.monotonic() >= deadline:
            raise AssertionError(f"no answer from {client.srv_name} within {timeout} s "
                                 f"({len(futures)} requests sent)")


def assert_bag_equals_csv(bag, csv_path) -> None:
    """The lockstep bag's trajectory and commands equal arm_experiment's run.csv bit for bit."""
    import numpy as np

    from arm_graph.bag_analysis import run_log_from_bag
    from arm_graph.run_io import read_run_csv

    csv = read_run_csv(csv_path)
    log = run_log_from_bag(bag)
    for i, j in enumerate(log.joint_names):
        assert np.array_equal(log.position[:, i], csv[f"q_{j}"]), j
        assert np.array_equal(log.command[:, i], csv[f"command_{j}"], equal_nan=True), j


def recorded_variants(msgs: dict, joint: str):
    """The variant ``joint``'s controller reported for each sample it stepped, in sample order, from
    its ``/<node>/status/values`` as its latched layout reads them (one value per sample, each once)."""
    import numpy as np

    from arm_graph.bag_analysis import controller_layouts, controller_values

    node = f"{joint}_controller"
    layout = controller_layouts(msgs)[node]
    values = controller_values(msgs, node, layout)
    at = layout.names.index("variant")
    assert sorted(values) == list(range(len(values))), f"{node}: samples missing from its values"
    return np.array([int(values[k][at]) for k in sorted(values)])


def run_on_a_terminal(args, env=None, stdout: bool = True, timeout: float = 240) -> tuple[int, str]:
    """Run ``args`` with its stderr, and its stdout unless ``stdout`` is False (then it goes
    nowhere), on a pseudo-terminal, as in a user's shell: (exit code, what the terminal showed)."""
    import pty

    leader, follower = pty.openpty()
    proc = subprocess.Popen(args, env=env, stdout=follower if stdout else subprocess.DEVNULL, stderr=follower,
                            stdin=subprocess.DEVNULL)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:   # the child closed its end
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    return proc.wait(timeout=timeout), b"".join(chunks).decode(errors="replace")
