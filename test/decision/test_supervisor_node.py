"""The supervisor node on the lockstep graph: sim, three MRAC joints, supervisor, recorder.

It must switch variants through the controllers' parameter services, give the
in-process supervised run bit for bit (so it is deterministic), record its
decisions, and survive a controller that refuses every variant.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from arm_interfaces import topics
from arm_graph.bag import read_bag
from arm_interfaces.messages import sample_of, status_values
from ros_harness import assert_bag_equals_csv, NodeProcess, fresh_domain, node_processes, ros_env

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "1.0"
PERIOD_NS = 10_000_000


def _variants(msgs, joint):
    per_k = {sample_of(m.header.stamp, PERIOD_NS): int(status_values(m)["variant"])
             for _, m in msgs[topics.controller_status_topic(f"{joint}_controller")]}
    return np.array([per_k[k] for k in sorted(per_k)])


def test_rule_supervised_graph_equals_the_engine_and_records_its_decisions(tmp_path):
    bag = tmp_path / "supervised"
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", "composite", "--controller",
                        "mrac2", "--supervisor", "rules", "--duration", DURATION, "--bag", str(bag), "--quiet",
                        "--isolated", "--domain-id", str(fresh_domain())], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "experiment"
    e = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", "composite",
                        "--controller", "mrac2", "--supervisor", "rules", "--duration", DURATION, "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert e.returncode == 0, e.stdout + e.stderr
    assert_bag_equals_csv(bag, out / "composite" / "mrac2+rules" / "run.csv")

    msgs = read_bag(bag)
    decisions = msgs[topics.SUPERVISOR_DECISIONS]
    steps = round(float(DURATION) / 0.01)
    assert len(decisions) == steps                      # one per controlled sample
    switches = 0
    for j in ("joint_1", "joint_2", "joint_3"):
        v = _variants(msgs, j)
        decided = {sample_of(m.header.stamp, PERIOD_NS): st for _, m in decisions for st in m.status if st.name == j}
        for k in range(steps - 1):
            st = decided[k]
            assert st.message.startswith("rule") or st.message == "load", st.message   # each carries its rule
            assert v[k + 1] == int(status_values_of(st)["variant"]), (j, k)              # in force from k+1
            if v[k + 1] != v[k]:
                switches += 1
                assert status_values_of(st)["request"] == "set"
    assert switches >= 2


def status_values_of(status):
    return {kv.key: kv.value for kv in status.values}


def test_a_controller_that_refuses_variants_leaves_the_run_going(tmp_path):
    """joint_2's node is a PID (a stale node of another type): every variant request is refused."""
    domain = fresh_domain()
    env = ros_env(domain)
    bag = tmp_path / "refused"
    common = ["-p", "control_period:=0.01"]
    with node_processes() as procs:
        rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={bag}"], env)
        procs.append(rec)
        for joint, law in (("joint_1", "mrac2"), ("joint_2", "pid"), ("joint_3", "mrac2")):
            procs.append(NodeProcess("nn_controllers.controller_node",
                                     ["-r", f"__node:={joint}_controller", "-p", f"joint:={joint}",
                                      "-p", f"controller:={law}", *common], env))
        sup = NodeProcess("rule_supervisor.supervisor_node",
                          ["-p", "mode:=rules", "-p", "max_retries:=2", "-p", "service_timeout:=5.0", *common], env)
        procs.append(sup)
        sim = NodeProcess("stanford_arm_sim.sim_node",
                          ["-p", "scenario:=composite", "-p", "duration:=0.8", "-p", "required_subscribers:=5",
                           "-p", "required_command_publishers:=3", "-p", "wait_for_supervisor:=true", *common], env)
        procs.append(sim)
        assert sim.wait(120) == 0, sim.output
        for p in procs[1:-1]:
            assert p.stop() == 0, p.output
        assert rec.stop() == 0, rec.output
    assert "joint_2_controller reports no MRAC estimates" in sup.output
    assert "/joint_2_controller refused variant 1" in sup.output
    assert "Traceback" not in sup.output
    msgs = read_bag(bag)
    refused = [st for _, m in msgs[topics.SUPERVISOR_DECISIONS] for st in m.status
               if st.name == "joint_2" and status_values_of(st)["request"].startswith("refused")]
    assert refused, "the refusal is in the bag"
    assert len(msgs[topics.JOINT_STATES]) == 81
    # The other joints are still switched: joint_1 goes to control 1 at the acceleration jump (Rule 2).
    joint_1 = [st for _, m in msgs[topics.SUPERVISOR_DECISIONS] for st in m.status if st.name == "joint_1"]
    requests = [status_values_of(st)["request"] for st in joint_1 if status_values_of(st)["request"] != "none"]
    assert requests and all(r == "set" for r in requests), (requests, sup.output[-3000:])
    assert any(int(status_values(m)["variant"]) == 1
               for _, m in msgs[topics.controller_status_topic("joint_1_controller")]), sup.output[-3000:]


def test_mode_switches_at_run_time_and_bad_modes_are_refused():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    from ros_harness import probe_node, spin_until

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        sup = NodeProcess("rule_supervisor.supervisor_node", ["-p", "mode:=rules"], ros_env(domain))
        procs.append(sup)
        set_client = node.create_client(SetParameters, "/supervisor/set_parameters")
        get_client = node.create_client(GetParameters, "/supervisor/get_parameters")
        spin_until(ex, set_client.service_is_ready, 60, "/supervisor/set_parameters")

        def set_mode(value):
            f = set_client.call_async(SetParameters.Request(parameters=[Parameter(
                name="mode", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))]))
            spin_until(ex, f.done, 30, "answer")
            return f.result().results[0]

        bad = set_mode("astrology")
        assert not bad.successful and "mode must be one of" in bad.reason
        for mode in ("classifier", "off", "rules"):
            assert set_mode(mode).successful, mode
        spin_until(ex, get_client.service_is_ready, 30, "/supervisor/get_parameters")
        f = get_client.call_async(GetParameters.Request(names=["mode"]))
        spin_until(ex, f.done, 30, "answer")
        assert f.result().values[0].string_value == "rules"
        assert sup.alive()
        assert sup.stop() == 0 and "Traceback" not in sup.output
