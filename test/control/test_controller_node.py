"""The joint_controller node over DDS: parameter validation, start-up errors, one step."""
from __future__ import annotations

import math
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

from ros_harness import NodeProcess, call_service, fresh_domain, node_processes, probe_node, ros_env, spin_until

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)


def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def _call(node, ex, client, request):
    return call_service(ex, client, request)


def test_rejected_parameters_say_why_and_keep_old_values():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = NodeProcess("nn_controllers.controller_node",
                           ["-r", "__node:=joint_1_controller", "-p", "joint:=joint_1", "-p", "controller:=pid",
                            "-p", "kp:=321.0"], ros_env(domain))
        procs.append(ctrl)
        set_client = node.create_client(SetParameters, "/joint_1_controller/set_parameters")
        get_client = node.create_client(GetParameters, "/joint_1_controller/get_parameters")
        bad = {"negative gain": _double("kp", -1.0), "NaN gain": _double("kd", math.nan),
               "out of range": _double("ki", 1e12)}
        for why, prm in bad.items():
            result = _call(node, ex, set_client, SetParameters.Request(parameters=[prm])).results[0]
            assert not result.successful, why
            assert prm.name in result.reason, result.reason
        read_only = Parameter(name="controller", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                      string_value="computed_torque"))
        assert not _call(node, ex, set_client, SetParameters.Request(parameters=[read_only])).results[0].successful
        good = _call(node, ex, set_client, SetParameters.Request(parameters=[_double("kd", 99.0)])).results[0]
        assert good.successful, good.reason
        values = _call(node, ex, get_client, GetParameters.Request(names=["kp", "kd", "ki", "controller"])).values
        assert [values[0].double_value, values[1].double_value, values[3].string_value] == [321.0, 99.0, "pid"]
        assert values[2].double_value == 2000.0
        assert ctrl.alive()
        assert ctrl.stop() == 0
        assert "Traceback" not in ctrl.output


@pytest.mark.parametrize("args, message", [
    (["-p", "controller:=no_such_law"], "unknown controller type 'no_such_law'"),
    (["-p", "joint:=joint_9"], "joint must be one of"),
    (["-p", "kp:=-3.0"], "kp out of range"),
])
def test_bad_startup_parameters_exit_2_with_a_reason(args, message):
    domain = fresh_domain()
    with node_processes() as procs:
        p = NodeProcess("nn_controllers.controller_node", args, ros_env(domain))
        procs.append(p)
        code = p.wait(30)
        assert code == 2, p.output
        assert message in p.output
        assert "Traceback" not in p.output


def test_the_controller_subscribes_to_the_samples_only_once_its_publishers_are_matched():
    """The simulator starts once every controller subscribes to its samples; a controller
    subscribes only when its command and status publishers have matched the subscribers the
    launcher counted, so its answer to sample 0 cannot be lost to one still being matched."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    from sensor_msgs.msg import JointState

    def controller_subscribes():
        return any(i.node_name == "joint_2_controller" for i in node.get_subscriptions_info_by_topic("/joint_states"))

    def grace(seconds=1.0):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = NodeProcess("nn_controllers.controller_node",
                           ["-r", "__node:=joint_2_controller", "-p", "joint:=joint_2", "-p", "controller:=pid",
                            "-p", "required_command_subscribers:=1", "-p", "required_status_subscribers:=1",
                            "-p", "required_status_text_subscribers:=1"],
                           ros_env(domain))
        procs.append(ctrl)
        client = node.create_client(GetParameters, "/joint_2_controller/get_parameters")
        values = _call(node, ex, client, GetParameters.Request(
            names=["required_command_subscribers", "required_status_subscribers",
                   "required_status_text_subscribers"])).values
        assert [v.integer_value for v in values] == [1, 1, 1]
        grace()
        assert not controller_subscribes(), "subscribed with no subscriber of its publishers"
        node.create_subscription(JointState, "/joint_commands", lambda m: None, 10)   # reliable, volatile
        grace()
        assert not controller_subscribes(), "subscribed while its values topic had no subscriber"
        node.create_subscription(Float64MultiArray, "/joint_2_controller/status/values", lambda m: None, 10)
        grace()
        assert not controller_subscribes(), "subscribed while its status text had no subscriber"
        node.create_subscription(DiagnosticArray, "/joint_2_controller/status", lambda m: None, 10)
        spin_until(ex, controller_subscribes, 30, "the controller's /joint_states subscription")
        assert ctrl.stop() == 0 and "Traceback" not in ctrl.output


@pytest.mark.parametrize("weights, message", [
    ("absent.json", "absent.json: no such file"),
    ("corrupt.json", "corrupt.json: not valid JSON"),
    ("other_delays.json", "joint_1 was trained with delays (m1..m6) = (3, 2, 0, 3, 2, 1), the controller has "
                          "(2, 2, 0, 2, 2, 1)"),
])
def test_a_bad_dnn_weights_file_stops_the_node_with_one_line(tmp_path, weights, message):
    import json

    from nn_controllers.dnn import default_weights_file

    (tmp_path / "corrupt.json").write_text("{not json")
    doc = json.loads(default_weights_file().read_text())
    doc["joints"]["joint_1"]["delays"] = [3, 2, 0, 3, 2, 1]
    (tmp_path / "other_delays.json").write_text(json.dumps(doc))
    domain = fresh_domain()
    with node_processes() as procs:
        p = NodeProcess("nn_controllers.controller_node",
                        ["-p", "controller:=dnn", "-p", f"weights_file:={tmp_path / weights}"], ros_env(domain))
        procs.append(p)
        code = p.wait(30)
        assert code == 2, p.output
        assert message in p.output and str(tmp_path) in p.output
        assert "Traceback" not in p.output
        errors = [line for line in p.output.splitlines() if line.startswith("error:")]
        assert len(errors) == 1, p.output


def _string(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))


def _bool(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value))


def test_vsc_refuses_out_of_range_gains_and_slopes_over_the_service():
    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        ctrl = NodeProcess("nn_controllers.controller_node",
                           ["-r", "__node:=joint_2_controller", "-p", "joint:=joint_2", "-p", "controller:=vsc",
                            "-p", "p:=8.0", "-p", "adaptive:=true"], ros_env(domain))
        procs.append(ctrl)
        set_client = node.create_client(SetParameters, "/joint_2_controller/set_parameters")
        get_client = node.create_client(GetParameters, "/joint_2_controller/get_parameters")
        bad = {"negative p": [_double("p", -1.0)], "zero slope": [_double("c", 0.0)],
               "zero lambda": [_double("lam", 0.0)], "zero p_max": [_double("p_max", 0.0)],
               "unknown surface": [_string("surface", "plane")], "unknown source": [_string("source", "oracle")],
               "p_line above p_max": [_double("p_line", 50.0)]}
        for why, prms in bad.items():
            result = _call(node, ex, set_client, SetParameters.Request(parameters=prms)).results[0]
            assert not result.successful, why
            assert prms[0].name in result.reason, (why, result.reason)
        good = _call(node, ex, set_client, SetParameters.Request(parameters=[_double("c", 2.2)])).results[0]
        assert good.successful, good.reason
        names = ["p", "c", "lam", "p_max", "surface", "p_line", "adaptive"]
        values = _call(node, ex, get_client, GetParameters.Request(names=names)).values
        assert [v.double_value for v in values[:4]] == [8.0, 2.2, 5.0, 20.0]
        assert values[4].string_value == "line" and values[5].double_value == 1.0 and values[6].bool_value
        assert ctrl.alive()
        assert ctrl.stop() == 0
        assert "Traceback" not in ctrl.output


def test_a_change_is_validated_once_on_set_and_only_assembled_after(monkeypatch):
    """The same config used to be validated three times: on set, again when queued, and in
    Mrac.reconfigure. Now once, on set; what is queued and applied is that accepted config."""
    import rclpy
    from rclpy.parameter import Parameter as RclpyParameter

    from nn_controllers.controller_node import JointControllerNode
    from nn_controllers.mrac import MracConfig

    checks = []
    real = MracConfig.validate
    monkeypatch.setattr(MracConfig, "validate", lambda self: checks.append(self.variant) or real(self))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        node = JointControllerNode("joint_1_controller", context=ctx, cli_args=[
            "--ros-args", "-p", "joint:=joint_1", "-p", "controller:=mrac2"])
        checks.clear()
        assert node.set_parameters([RclpyParameter("variant", value=3)])[0].successful
        assert checks == [3], "validated on set, not again when queued"
        assert [cfg.variant for _, cfg in node.scheduled] == [3]
        node._apply_scheduled(0)
        assert checks == [3] and node.law.config.variant == 3, "nor when the law takes it"
        assert not node.set_parameters([RclpyParameter("variant", value=7)])[0].successful
        assert node.scheduled == [] and node.law.config.variant == 3
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_a_supervised_controller_steps_k_plus_1_only_after_the_supervisors_signal_of_k():
    """Issue 25: the simulator no longer waits for the supervisor; a supervised controller does,
    before stepping k+1, for /supervisor/settled of k, by when the supervisor's request
    apply_at_sample = k+1 has been answered: so a decision of k is in force at k+1. A forged
    signal does not release it, and a long wait is said in one line."""
    import rclpy
    from rclpy.parameter import Parameter as RclpyParameter
    from rclpy.serialization import serialize_message

    from arm_interfaces.cdr import JointStateReader, read_float64_array
    from arm_interfaces.diagnostics import MracDiagnostics
    from arm_interfaces.messages import encode_sample, settled_msg, trajectory_msg
    import nn_controllers.controller_node as cn
    from stanford_arm_sim.dh import ARM_JOINTS
    from stanford_arm_sim.plant import ArmSimulation, PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    period_ns = 10_000_000
    sim = ArmSimulation(load_scenario("composite"), PlantConfig())
    sent = []

    read = JointStateReader([(ARM_JOINTS, 3, 3, 3)]).read

    def sample():
        js, _, _, _ = encode_sample(ARM_JOINTS, sim.observe(), period_ns)
        return {"state": read(js)}                  # as the node's assembler slots it

    r = sim.reference
    trajectory = serialize_message(trajectory_msg(ARM_JOINTS, period_ns, r.position, r.velocity, r.acceleration))

    class Log:
        def __init__(self):
            self.lines = []

        def warning(self, text):
            self.lines.append(text)

        error = info = debug = warning

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        node = cn.JointControllerNode("joint_1_controller", context=ctx, cli_args=[
            "--ros-args", "-p", "joint:=joint_1", "-p", "controller:=mrac2", "-p", "variant:=2",
            "-p", "wait_for_supervisor:=true"])
        log = Log()
        node.get_logger = lambda: log
        node.pub_values.publish = sent.append
        node.pub_values.get_subscription_count = lambda: 1    # as if the supervisor had matched it
        assert node.reference.take(trajectory)
        node._step(0, sample())                     # sample 0 follows no decision: stepped at once
        assert node.last_k == 0 and len(sent) == 1
        sim.advance([0.0, 0.0, 0.0])
        node._step(1, sample())                     # sample 1 waits for the supervisor's signal of 0
        assert node.last_k == 0 and len(sent) == 1
        # The supervisor's request for sample 1, answered before it signals sample 0 settled.
        assert node.set_parameters_atomically([RclpyParameter("apply_at_sample", value=1),
                                               RclpyParameter("variant", value=1)]).successful
        node._on_settled(serialize_message(settled_msg(period_ns // 2, ["joint_1"], [0.5])))  # off the grid
        node._on_settled(b"\x00\x01\x00\x00\x00")                                           # no stamp
        assert node.last_k == 0 and node.assembler.refused == 2
        node.waiting = node.waiting[:2] + (time.monotonic() - 2 * cn.SUPERVISOR_WAIT_WARNING_S, False)
        node._check_waiting()
        node._check_waiting()
        said = [line for line in log.lines if "waited" in line]
        assert said == [f"sample 1 has waited {cn.SUPERVISOR_WAIT_WARNING_S:g} s for the supervisor: no "
                        "/supervisor/settled for sample 0 (settled up to sample -1); is /supervisor running?"]
        node._on_settled(serialize_message(settled_msg(0, ["joint_1", "joint_2", "joint_3"], [float("nan")] * 3)))
        assert node.last_k == 1 and len(sent) == 2
        numbers = read_float64_array(sent[-1]).data     # sent serialized, as the supervisor reads it
        assert MracDiagnostics.from_numbers(node.layout.record_numbers(numbers)).variant == 1, \
            "the decision of sample 0 is in force at sample 1"
        node.destroy_node()

        # Unsupervised, nothing waits.
        free = cn.JointControllerNode("joint_2_controller", context=ctx, cli_args=[
            "--ros-args", "-p", "joint:=joint_2", "-p", "controller:=mrac2"])
        free.reference.take(trajectory)
        free._step(1, sample())
        assert free.last_k == 1
        free.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
