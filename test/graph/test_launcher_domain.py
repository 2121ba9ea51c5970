"""arm_launch runs on the shell's ROS_DOMAIN_ID, so a second process of the same environment sees it.

The domain is claimed with claim_domain (exclusive on this machine) and
discovery is localhost-only, so the test never hears nor disturbs another run.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from arm_graph.launcher import env_domain_id, user_env
from ros_harness import fresh_domain

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

# A separate process, as `ros2 node list` in a second shell would be: it only knows
# the environment. It subscribes to /joint_states and the latched reference (the launcher
# waits for it through --extra-subscribers 1), lists the graph's nodes, and reports
# what it saw.
OBSERVER = r"""
import json, sys, time
import rclpy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
rclpy.init()
node = rclpy.create_node("second_shell")
got = []
node.create_subscription(JointState, "/joint_states", lambda m: got.append(m.header.stamp.nanosec), 1000)
node.create_subscription(JointTrajectory, "/reference/trajectory", lambda m: None, 1000, raw=True)
names = set()
# Every node the test asserts on: discovery names them one by one, in no set order.
want = {"arm_sim", "joint_1_controller", "joint_2_controller", "joint_3_controller"}
deadline = time.monotonic() + 120
while time.monotonic() < deadline and not (len(got) >= 10 and want <= names):
    rclpy.spin_once(node, timeout_sec=0.05)
    names |= {n for n, ns in node.get_node_names_and_namespaces()}
print(json.dumps({"nodes": sorted(names), "joint_states": len(got)}), flush=True)
"""


def test_the_graph_runs_on_the_environments_domain_and_a_second_process_sees_it():
    import json

    domain = fresh_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    env.pop("ROS_STATIC_PEERS", None)
    observer = subprocess.Popen([sys.executable, "-c", OBSERVER], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        launch = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", "step",
                                 "--controller", "pid", "--duration", "0.5", "--extra-subscribers", "1"],
                                env=env, capture_output=True, text=True, timeout=240)
        out, err = observer.communicate(timeout=120)
    finally:
        if observer.poll() is None:
            observer.kill()
            observer.communicate()
    assert launch.returncode == 0, launch.stdout + launch.stderr
    first = launch.stdout.splitlines()[0]
    assert f"ROS_DOMAIN_ID={domain}" in first and "isolated" not in first, first
    seen = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    assert {"arm_sim", "joint_1_controller", "joint_2_controller", "joint_3_controller"} <= set(
        seen.get("nodes", ())), out + err
    assert seen["joint_states"] >= 10


def test_the_domain_comes_from_the_environment_and_is_0_when_unset(monkeypatch):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    monkeypatch.setenv("ROS_STATIC_PEERS", "192.168.0.7")
    assert env_domain_id() == 0
    env = user_env(None)
    # The user's discovery settings pass through untouched.
    assert (env["ROS_DOMAIN_ID"], env["ROS_AUTOMATIC_DISCOVERY_RANGE"], env["ROS_STATIC_PEERS"]) == \
        ("0", "SUBNET", "192.168.0.7")
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert user_env(None)["ROS_DOMAIN_ID"] == "42"
    assert user_env(7)["ROS_DOMAIN_ID"] == "7"   # --domain-id wins


def test_isolated_claims_a_private_localhost_domain(monkeypatch):
    from arm_graph.launcher import isolated_env

    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    monkeypatch.setenv("ROS_STATIC_PEERS", "192.168.0.7")
    a, b = isolated_env(None), isolated_env(None)
    assert a["ROS_DOMAIN_ID"] != b["ROS_DOMAIN_ID"] and "42" not in (a["ROS_DOMAIN_ID"], b["ROS_DOMAIN_ID"])
    # Never the environment's own domain (before, each pick was it once in 200; a test run met it).
    assert "42" not in {isolated_env(None)["ROS_DOMAIN_ID"] for _ in range(40)}
    assert a["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and "ROS_STATIC_PEERS" not in a


@pytest.mark.parametrize("value", ["abc", "300", "-1"])
def test_a_bad_ros_domain_id_in_the_environment_is_one_line_exit_2(value):
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", "step", "--duration", "0.1"],
                       env=dict(os.environ, ROS_DOMAIN_ID=value), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == f"arm_launch: error: ROS_DOMAIN_ID={value!r} in the environment is not a domain " \
                               "id in 0..232"
