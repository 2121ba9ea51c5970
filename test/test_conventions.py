"""Conventions written in one place: each test fails if a second copy appears in the sources.

The node name of a controller, the joints of the arm, the rclpy QoS profile and the message
class of a type name each have one definition; a duplicated dataclass field is ruff's (PIE794).
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from arm_interfaces.topics import (controller_layout_topic, controller_node_name, controller_status_topic,
                                   controller_topics, controller_values_topic)
from stanford_arm_sim.dh import ARM_JOINTS, STANFORD_DH
from stanford_arm_sim.urdf import URDF_FILE

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("arm_interfaces", "arm_networks", "stanford_arm_sim", "nn_controllers", "rule_supervisor",
            "arm_runtime", "arm_graph", "arm_studies")


def sources() -> dict[str, str]:
    return {str(p.relative_to(ROOT)): p.read_text() for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def where(pattern: str) -> set[str]:
    rx = re.compile(pattern)
    return {path for path, text in sources().items() if rx.search(text)}


def test_the_controller_node_name_is_spelled_only_in_topics():
    assert controller_node_name("joint_2") == "joint_2_controller"
    assert controller_node_name(None) == controller_node_name("all") == "arm_controller"
    assert controller_status_topic(controller_node_name("joint_1")) == "/joint_1_controller/status"
    assert controller_values_topic("joint_1_controller") == "/joint_1_controller/status/values"
    assert controller_layout_topic("arm_controller") == "/arm_controller/status/layout"
    assert set(controller_topics("x")) == {"/x/status", "/x/status/values", "/x/status/layout"}
    # An f-string ending a joint in `_controller`, or the central node's name as a literal.
    assert where(r"\}_controller\b") == {"arm_interfaces/topics.py"}
    assert where(r"[\"']arm_controller[\"']") == {"arm_interfaces/topics.py"}


def test_the_joints_come_from_the_model():
    assert where(r"joint_names\(3\)") == {"stanford_arm_sim/dh.py"}
    assert ARM_JOINTS == tuple(link.name for link in STANFORD_DH[:3])
    urdf = (ROOT / URDF_FILE).read_text()
    assert re.findall(r'<joint name="(joint_\d)"', urdf) == list(ARM_JOINTS)


@pytest.mark.parametrize("pattern, home", [
    (r"== \"reliable\" else ReliabilityPolicy|ReliabilityPolicy\.RELIABLE if \w+\.reliability", "arm_interfaces/ros_qos.py"),
    (r"import_module\(f\"\{package\}\.\{kind\}\"\)", "arm_interfaces/ros_qos.py"),
])
def test_one_qos_translation_and_one_message_class_lookup(pattern, home):
    assert where(pattern) == {home}


def test_nodes_declare_their_parameters_from_a_schema():
    assert where(r"\.declare_parameter\(") == {"arm_interfaces/node_params.py"}
