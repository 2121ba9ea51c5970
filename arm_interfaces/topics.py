"""Topic names, message types and QoS of the graph: one table every node uses.

All data topics are reliable with a deep history so that neither a controller
nor the recorder ever loses a sample (the lockstep protocol depends on it and
the bag tests count it); ``/robot_description``, ``/arm_run`` and ``/reference/trajectory``
are latched (transient local).
This module imports no rclpy: the nodes build their ``QoSProfile`` from
:data:`QOS` so the recorder can write the same profile into the bag.
"""
from __future__ import annotations

from dataclasses import dataclass

# JointState.effort on both: the joint torques (N m; N on the prismatic joint 3), or, when the
# simulator's ``actuator`` parameter is ``dc_motor``, the armature voltages (V) of the joints'
# DC motors (stanford_arm_sim/motor.py); on /joint_states the effort applied over the last period.
JOINT_STATES = "/joint_states"
JOINT_COMMANDS = "/joint_commands"
# The reference of sample k and k+1 (trajectory_msgs/JointTrajectory, two points), every sample:
# for tools and the bag. The nodes follow REFERENCE_TRAJECTORY instead.
REFERENCE = "/reference"
# The run's whole reference (trajectory_msgs/JointTrajectory, point k at k T, one point past the
# last step), latched before sample 0: what the controllers and the supervisor follow
# (docs/decisions.md, 2026-12-21).
REFERENCE_TRAJECTORY = "/reference/trajectory"
# The simulator's status text (mode, level, run status, counters): on change, every
# STATUS_HEARTBEAT_S of simulated time, and at the end (docs/decisions.md, 2026-12-20).
ARM_STATUS = "/arm_status"
# Every sample's numbers (std_msgs/Float64MultiArray, the fields of ARM_VALUES_FIELDS in order):
# header-less, so the sample index k is its first field. Read by the supervisor and the recorder.
ARM_VALUES = "/arm_status/values"
# The run description (std_msgs/String, JSON), latched before sample 0: the final sample's index,
# the control period, the joints and the layout of ARM_VALUES (arm_interfaces.messages.run_description).
ARM_RUN = "/arm_run"
CLOCK = "/clock"
ROBOT_DESCRIPTION = "/robot_description"
PARAMETER_EVENTS = "/parameter_events"
ROSOUT = "/rosout"

SIM_NODE = "arm_sim"
RECORDER_NODE = "bag_recorder"
SUPERVISOR_NODE = "supervisor"
SUPERVISOR_DECISIONS = "/supervisor/decisions"
# The supervisor's per-sample completion signal (sensor_msgs/JointState stamped t_k): every variant
# request of sample k is settled. ``name``: the joints decided on at k; ``position``: each one's score.
SUPERVISOR_SETTLED = "/supervisor/settled"


@dataclass(frozen=True)
class Qos:
    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 1000


DATA_QOS = Qos()
LATCHED_QOS = Qos(durability="transient_local", depth=1)
# A node's reader of a latched topic it needs (the run description, the reference): as deep as a
# data topic's, so that messages from another publisher arriving before it is taken cannot push
# the one latched message out of a one-deep queue; the simulator sends it once.
LATCHED_READER_QOS = Qos(durability="transient_local")


CENTRAL_CONTROLLER_NODE = "arm_controller"

# (name, unit, meaning) of each number on ARM_VALUES, in order; the run description carries it.
ARM_VALUES_FIELDS = (
    ("sample", "1", "the sample index k these numbers belong to (t_k = k T)"),
    ("power", "1", "1: the motors are energized, 0: power failure"),
    ("load", "1", "1: an unknown load is grasped, 0: none"),
)
# The status text's heartbeat: at least one /arm_status per second of simulated time.
STATUS_HEARTBEAT_S = 1.0


def controller_node_name(joint: str | None) -> str:
    """A controller node's name: ``<joint>_controller`` for a decentralized law, ``arm_controller``
    for a centralized one (``joint`` None or ``"all"``). The one place this convention is written."""
    return CENTRAL_CONTROLLER_NODE if joint in (None, "all") else f"{joint}_controller"


def controller_status_topic(node_name: str) -> str:
    """Each controller node's status text, ``/<node>/status``: on change, every
    STATUS_HEARTBEAT_S of simulated time and at the end (docs/decisions.md, 2026-12-21)."""
    return f"/{node_name}/status"


def controller_values_topic(node_name: str) -> str:
    """Each controller node's per-sample numbers, ``/<node>/status/values``
    (std_msgs/Float64MultiArray, header-less): ``[sample, command per joint, the law's
    diagnostics record in field order]``, as its layout says. Read by the supervisor and the recorder."""
    return f"{controller_status_topic(node_name)}/values"


def controller_layout_topic(node_name: str) -> str:
    """Each controller node's layout of its values (std_msgs/String, JSON, latched before its
    first sample: arm_interfaces.messages.status_layout)."""
    return f"{controller_status_topic(node_name)}/layout"


def controller_topics(node_name: str) -> dict[str, tuple[str, Qos]]:
    """topic -> (type, qos) of what a controller node publishes besides /joint_commands."""
    return {controller_status_topic(node_name): ("diagnostic_msgs/msg/DiagnosticArray", DATA_QOS),
            controller_values_topic(node_name): ("std_msgs/msg/Float64MultiArray", DATA_QOS),
            controller_layout_topic(node_name): ("std_msgs/msg/String", LATCHED_QOS)}


# topic -> (type, qos) of the topics the simulator and controllers publish; the
# recorder subscribes to all of them before the run starts (parameter events
# above all: a variant switch requested early must be in the bag).
GRAPH_TOPICS = {
    PARAMETER_EVENTS: ("rcl_interfaces/msg/ParameterEvent", DATA_QOS),
    ROSOUT: ("rcl_interfaces/msg/Log", DATA_QOS),
    JOINT_STATES: ("sensor_msgs/msg/JointState", DATA_QOS),
    JOINT_COMMANDS: ("sensor_msgs/msg/JointState", DATA_QOS),
    REFERENCE: ("trajectory_msgs/msg/JointTrajectory", DATA_QOS),
    REFERENCE_TRAJECTORY: ("trajectory_msgs/msg/JointTrajectory", LATCHED_QOS),
    ARM_STATUS: ("diagnostic_msgs/msg/DiagnosticArray", DATA_QOS),
    ARM_VALUES: ("std_msgs/msg/Float64MultiArray", DATA_QOS),
    ARM_RUN: ("std_msgs/msg/String", LATCHED_QOS),
    CLOCK: ("rosgraph_msgs/msg/Clock", DATA_QOS),
    ROBOT_DESCRIPTION: ("std_msgs/msg/String", LATCHED_QOS),
    # Part of the lockstep protocol (the supervised controllers wait for it): recorded from the start.
    SUPERVISOR_SETTLED: ("sensor_msgs/msg/JointState", DATA_QOS),
}
