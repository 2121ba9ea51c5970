"""The arm graph under ``ros2 launch`` (needs a full ROS 2 install: launch, launch_ros).

    ros2 launch nn_arm_control arm.launch.py scenario:=step controller:=mrac2 supervisor:=rules bag:=bags/run1

The same nodes, names and parameters as ``arm_launch`` (one function,
``arm_graph.launcher.graph_nodes``, makes both node lists), on the environment's
ROS_DOMAIN_ID. When ``arm_sim`` has run the scenario the whole launch shuts down: the
controllers, the supervisor and the recorder get SIGINT and the recorder closes the bag. A
node that exits with a non-zero code (``arm_sim`` included) ends the launch with an error, so
``ros2 launch`` exits 1; so do bad arguments, refused by ``arm_launch``'s own checks before any
node starts. ``ros2 launch -s nn_arm_control arm.launch.py`` lists the arguments.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from arm_graph.launch_arguments import PACKAGE, arguments, options_from_arguments
from arm_graph.launcher import check_options, graph_nodes
from arm_interfaces.topics import SIM_NODE


def _exit_handler(name: str, state: dict):
    def on_exit(event, context):
        if name == SIM_NODE:
            state["finished"] = True
        if event.returncode != 0:
            when = "" if state["finished"] else " before arm_sim finished"
            # launch turns an exception into a shutdown and exit code 1: the failure is not lost.
            raise RuntimeError(f"/{name} exited with code {event.returncode}{when}")
        if name == SIM_NODE:
            return [EmitEvent(event=Shutdown(reason="arm_sim finished the scenario"))]
        return None
    return on_exit


def _graph(context):
    options = options_from_arguments({a.name: LaunchConfiguration(a.name).perform(context) for a in arguments()})
    # arm_launch's up-front checks; a ValueError ends the launch with its one line, before any node starts.
    check_options(options)
    state = {"finished": False}
    actions = []
    for spec in graph_nodes(options):
        node = Node(package=PACKAGE, executable=spec.executable, name=spec.name,
                    ros_arguments=list(spec.ros_args), output="screen")
        actions.append(node)
        actions.append(RegisterEventHandler(OnProcessExit(target_action=node,
                                                          on_exit=_exit_handler(spec.name, state))))
    return actions


def generate_launch_description():
    declared = [DeclareLaunchArgument(a.name, default_value=a.default, description=a.description,
                                      **({"choices": list(a.choices)} if a.choices else {}))
                for a in arguments()]
    return LaunchDescription(declared + [OpaqueFunction(function=_graph)])
