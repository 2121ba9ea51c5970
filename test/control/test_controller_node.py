"""The joint_controller node over DDS: parameter validation, start-up errors, one step."""
from __future__ import annotations

import math

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

from ros_harness import NodeProcess, fresh_domain, node_processes, ros_env, spin_until, probe_node

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)


def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def _call(node, ex, client, request, timeout=10.0):
    spin_until(ex, lambda: client.service_is_ready(), timeout, f"service {client.srv_name}")
    future = client.call_async(request)
    spin_until(ex, future.done, timeout, "service response")
    return future.result()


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
