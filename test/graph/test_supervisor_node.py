"""The supervisor node on the lockstep graph: sim, three MRAC joints, supervisor, recorder.

It must switch variants through the controllers' parameter services, give the
in-process supervised run bit for bit (so it is deterministic), record its
decisions, and survive a controller that refuses every variant.
"""
from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from arm_interfaces import topics
from arm_graph.bag import read_bag
from arm_interfaces.messages import sample_of
from ros_harness import assert_bag_equals_csv, NodeProcess, fresh_domain, node_processes, recorded_variants, ros_env

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "1.0"
PERIOD_NS = 10_000_000


def _variants(msgs, joint):
    return recorded_variants(msgs, joint)


def test_rule_supervised_graph_equals_the_engine_and_records_its_decisions(tmp_path):
    bag = tmp_path / "supervised"
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--scenario", "composite", "--controller",
                        "mrac2", "--supervisor", "rules", "--duration", DURATION, "--drop-late-events", "--bag", str(bag), "--quiet",
                        "--isolated", "--domain-id", str(fresh_domain())], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "experiment"
    e = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", "composite",
                        "--controller", "mrac2", "--supervisor", "rules", "--duration", DURATION, "--drop-late-events", "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert e.returncode == 0, e.stdout + e.stderr
    assert_bag_equals_csv(bag, out / "composite" / "mrac2+rules" / "run.csv")

    msgs = read_bag(bag)
    steps = round(float(DURATION) / 0.01)
    # A signal per controlled sample; the supervisor says it again if the simulator re-sends a
    # sample (a stalled process on a busy machine), and then it must be the same.
    first = {}
    for _, m in msgs[topics.SUPERVISOR_SETTLED]:
        k = sample_of(m.header.stamp, PERIOD_NS)
        assert first.setdefault(k, m) == m, f"two different signals for sample {k}"
        assert list(m.name) == ["joint_1", "joint_2", "joint_3"] and all(np.isnan(m.position))  # rules: no score
    assert sorted(first) == list(range(steps))
    # The decisions go out on change only: a joint's entry when its variant, rule or request
    # outcome differs from its last one (far fewer than one per joint per sample).
    entries = {}
    for _, m in msgs[topics.SUPERVISOR_DECISIONS]:
        for st in m.status:
            values = status_values_of(st)
            entries.setdefault(st.name, {})[int(values["sample"])] = (values["variant"], st.message, values["request"])
    switches = 0
    for j in ("joint_1", "joint_2", "joint_3"):
        v = _variants(msgs, j)
        changes = entries[j]
        assert 0 in changes and len(changes) < steps / 2, (j, len(changes))
        last = None
        for k in range(steps - 1):
            if k in changes:
                assert changes[k] != last, (j, k)      # an entry is a change
                last = changes[k]
            variant, rule, request = last
            assert rule.startswith("rule") or rule == "load", rule   # each carries its rule
            assert v[k + 1] == int(variant), (j, k)                   # in force from k+1
            if v[k + 1] != v[k]:
                switches += 1
                assert request == "set" and k in changes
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
            # As the launcher starts them: each node joins once what it publishes is matched.
            procs.append(NodeProcess("nn_controllers.controller_node",
                                     ["-r", f"__node:={joint}_controller", "-p", f"joint:={joint}",
                                      "-p", f"controller:={law}", "-p", "required_command_subscribers:=2",
                                      "-p", "required_status_subscribers:=2", "-p", "wait_for_supervisor:=true",
                                      *common], env))
        sup = NodeProcess("rule_supervisor.supervisor_node",
                          ["-p", "mode:=rules", "-p", "max_retries:=2", "-p", "service_timeout:=5.0",
                           "-p", "required_subscribers:=5", "-p", "required_decision_subscribers:=1", *common], env)
        procs.append(sup)
        sim = NodeProcess("stanford_arm_sim.sim_node",
                          ["-p", "scenario:=composite", "-p", "duration:=0.8", "-p", "required_subscribers:=4",
                           "-p", "required_values_subscribers:=2", "-p", "required_command_publishers:=3",
                           "-p", "wait_for_supervisor:=true", *common], env)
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
    from arm_graph.bag_analysis import run_log_from_bag
    log = run_log_from_bag(bag)
    assert {d[0] for d in log.decisions} == set(range(80)), "a decision of every joint at every sample"
    assert any(d[1] == "joint_2" and d[2] == 1 for d in log.decisions)
    # Every sample of the run was published; a sample whose commands were overdue while joint_2's
    # refusals were retried is re-sent (resend_interval), so count distinct samples.
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs[topics.JOINT_STATES]]
    assert len(set(stamps)) == 81 and len(stamps) - len(set(stamps)) <= 2
    # The other joints are still switched: joint_1 goes to control 1 at the acceleration jump (Rule 2).
    joint_1 = [st for _, m in msgs[topics.SUPERVISOR_DECISIONS] for st in m.status if st.name == "joint_1"]
    requests = [status_values_of(st)["request"] for st in joint_1 if status_values_of(st)["request"] != "none"]
    assert requests and all(r == "set" for r in requests), (requests, sup.output[-3000:])
    assert (recorded_variants(msgs, "joint_1") == 1).any(), sup.output[-3000:]


def test_mode_switches_at_run_time_and_bad_modes_are_refused():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    from ros_harness import call_service, probe_node

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        sup = NodeProcess("rule_supervisor.supervisor_node", ["-p", "mode:=rules"], ros_env(domain))
        procs.append(sup)
        set_client = node.create_client(SetParameters, "/supervisor/set_parameters")
        get_client = node.create_client(GetParameters, "/supervisor/get_parameters")

        def set_mode(value):
            return call_service(ex, set_client, SetParameters.Request(parameters=[Parameter(
                name="mode", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))])).results[0]

        bad = set_mode("astrology")
        assert not bad.successful and "mode must be one of" in bad.reason
        for mode in ("classifier", "off", "rules"):
            assert set_mode(mode).successful, mode
        assert call_service(ex, get_client, GetParameters.Request(names=["mode"])).values[0].string_value == "rules"
        assert sup.alive()
        assert sup.stop() == 0 and "Traceback" not in sup.output


@pytest.mark.parametrize("extra, needle", [
    (["-p", "joints:=[joint_9]"], "joints must be distinct names among joint_1, joint_2, joint_3"),
    (["-p", "joints:=[joint_1, joint_1]"], "joints must be distinct"),
    (["-p", "params_file:={broken}"], "not valid YAML"),
    (["-p", "mode:='off'", "-p", "params_file:={broken}"], "not valid YAML"),
    (["-p", "params_file:=/no/such/supervisor.yaml"], "not found"),
])
def test_bad_supervisor_parameters_exit_2_with_one_line(tmp_path, extra, needle):
    broken = tmp_path / "broken.yaml"
    broken.write_text("supervisor:\n  ros__parameters:\n    mode: [unclosed\n")
    with node_processes() as procs:
        node = NodeProcess("rule_supervisor.supervisor_node", [a.format(broken=broken) for a in extra],
                           ros_env(fresh_domain()))
        procs.append(node)
        assert node.wait(30) == 2, node.output
    assert needle in node.output and "Traceback" not in node.output, node.output


class RecordingLog:
    """Stands in for a node's logger: (level, text) lines; info and debug count as warnings."""

    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(("error", text))

    def warning(self, text):
        self.lines.append(("warning", text))

    info = debug = warning


def test_realtime_overruns_are_a_counted_warning_not_an_error_stream():
    import rclpy
    from rule_supervisor.supervisor_node import SupervisorNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        for lockstep, level in ((False, "warning"), (True, "error")):
            node = SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", f"lockstep:={str(lockstep).lower()}"])
            log = RecordingLog()
            node.get_logger = lambda log=log: log
            node.current = (4, [], [])   # sample 4 still being settled
            for k in (5, 6, 7):
                node._on_sample(k, {})
            levels = [lv for lv, text in log.lines if "still being settled" in text]
            assert levels == ([level] if not lockstep else [level] * 3), log.lines
            assert node.skipped == 3
            node.finish()   # the count, once, at the end of the run
            assert log.lines[-1] == ("warning", "3 sample(s) skipped while an earlier one was being settled")
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_the_supervisor_subscribes_to_the_samples_only_once_it_can_reach_every_controller():
    """The simulator waits for the supervisor's subscriptions, so the run cannot start before
    every controller's parameter service is ready to the supervisor (no timeouts from slow
    discovery), nor before its decisions publisher has matched the simulator, nor before it has
    every controller's layout (to read their values by). Here the
    controllers and the simulator are stand-ins in the test process."""
    from rcl_interfaces.srv import SetParametersAtomically
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import SetParametersResult
    from sensor_msgs.msg import JointState

    from std_msgs.msg import String

    from arm_interfaces.diagnostics import MracDiagnostics
    from arm_interfaces.messages import StatusLayout
    from arm_interfaces.ros_qos import qos_profile
    from ros_harness import probe_node, spin_until

    def supervisor_subscribes(node, topic=topics.ARM_VALUES):
        return any(i.node_name == topics.SUPERVISOR_NODE for i in node.get_subscriptions_info_by_topic(topic))

    domain = fresh_domain()
    with node_processes() as procs, probe_node(domain) as (node, ex):
        sup = NodeProcess("rule_supervisor.supervisor_node", ["-p", "mode:=rules", "-p", "required_subscribers:=1",
                                                              "-p", "required_decision_subscribers:=1"],
                          ros_env(domain))
        procs.append(sup)
        own = node.create_client(SetParametersAtomically, "/supervisor/set_parameters_atomically")
        spin_until(ex, own.service_is_ready, 60, "the supervisor's own parameter service")
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert not supervisor_subscribes(node), "subscribed before any controller's service was there"
        answer = lambda request, response: SetParametersAtomically.Response(
            result=SetParametersResult(successful=True))
        for j in ("joint_1", "joint_2"):
            node.create_service(SetParametersAtomically, f"/{j}_controller/set_parameters_atomically", answer)
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert not supervisor_subscribes(node), "subscribed while /joint_3_controller was missing"
        node.create_service(SetParametersAtomically, "/joint_3_controller/set_parameters_atomically", answer)
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert not supervisor_subscribes(node), "subscribed before /supervisor/settled had its subscriber"
        node.create_subscription(JointState, topics.SUPERVISOR_SETTLED, lambda m: None, 10)  # reliable
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert not supervisor_subscribes(node), "subscribed before /supervisor/decisions had its subscriber"
        node.create_subscription(DiagnosticArray, topics.SUPERVISOR_DECISIONS, lambda m: None, 10)
        grace_end = time.monotonic() + 1.0
        while time.monotonic() < grace_end:
            ex.spin_once(timeout_sec=0.05)
        assert not supervisor_subscribes(node), "subscribed before it had every controller's layout"
        # The controllers' layouts, latched as a controller latches its own when it is built.
        layouts = []
        for j in ("joint_1", "joint_2", "joint_3"):
            name = topics.controller_node_name(j)
            pub = node.create_publisher(String, topics.controller_layout_topic(name), qos_profile(topics.LATCHED_QOS))
            pub.publish(StatusLayout.of(name, "mrac2", [j], MracDiagnostics).message())
            layouts.append(pub)
        spin_until(ex, lambda: supervisor_subscribes(node), 30, "the supervisor's /arm_status/values subscription")
        # No bundled decision unit reads the plant's state: the sample is its values, not /joint_states.
        assert not supervisor_subscribes(node, topics.JOINT_STATES)
        assert sup.stop() == 0 and "Traceback" not in sup.output
        assert "subscribed to the samples" in sup.output
        assert "reports no MRAC estimates" not in sup.output


def test_common_selection_switches_every_joint_at_the_same_sample(tmp_path):
    """selection:=common (Sec. 3.5.4): one selection for all joints, so all three controllers
    change variant at the same samples, and the graph gives the in-process common-mode run."""
    from arm_runtime.engine import build_controllers, run_closed_loop
    from rule_supervisor.registry import build_supervisor
    from stanford_arm_sim.scenario import load_scenario
    import dataclasses

    from nn_controllers.registry import default_params_file

    params = default_params_file("mrac")      # as the launcher gives the controller nodes
    domain = fresh_domain()
    env = ros_env(domain)
    bag = tmp_path / "common"
    common = ["-p", "control_period:=0.01"]
    with node_processes() as procs:
        rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={bag}"], env)
        procs.append(rec)
        for joint in ("joint_1", "joint_2", "joint_3"):
            # As the launcher starts them: each node joins once the recorder (and the simulator,
            # the supervisor) hear what it publishes, or the bag may miss a joint's first samples.
            procs.append(NodeProcess("nn_controllers.controller_node",
                                     ["-r", f"__node:={joint}_controller", "-p", f"joint:={joint}",
                                      "-p", "controller:=mrac2", "--params-file", str(params),
                                      "-p", "required_command_subscribers:=2", "-p", "required_status_subscribers:=2",
                                      "-p", "wait_for_supervisor:=true", *common], env))
        procs.append(NodeProcess("rule_supervisor.supervisor_node",
                                 ["-p", "mode:=rules", "-p", "selection:=common", "-p", "required_subscribers:=5",
                                  "-p", "required_decision_subscribers:=1", *common], env))
        sim = NodeProcess("stanford_arm_sim.sim_node",
                          ["-p", "scenario:=composite", "-p", f"duration:={DURATION}", "-p", "required_subscribers:=4",
                           "-p", "required_values_subscribers:=2", "-p", "required_command_publishers:=3",
                           "-p", "wait_for_supervisor:=true", *common], env)
        procs.append(sim)
        assert sim.wait(120) == 0, sim.output
        for p in procs[1:-1]:
            assert p.stop() == 0, p.output
        assert rec.stop() == 0, rec.output
    msgs = read_bag(bag)
    v = np.array([_variants(msgs, j) for j in ("joint_1", "joint_2", "joint_3")])
    assert (v == v[0]).all()                                   # every joint, every sample
    assert (np.diff(v[0]) != 0).sum() >= 1                      # and it does switch
    sc = dataclasses.replace(load_scenario("composite"), duration=float(DURATION))
    log = run_closed_loop(sc, build_controllers("mrac2", ("joint_1", "joint_2", "joint_3"), 0.01),
                          supervisor=build_supervisor("rules", ("joint_1", "joint_2", "joint_3"), 0.01,
                                                      overrides={"selection": "common"}))
    np.testing.assert_array_equal(v.T, log.variant[:v.shape[1]])


def test_a_mode_switch_builds_its_unit_when_set_and_refuses_one_that_cannot_be_built(tmp_path, monkeypatch):
    """The unit (the classifier's weights file) used to be read in the sample callback, holding up
    that sample's decisions, and a missing file raised there; now the set builds it or is refused."""
    import rclpy
    from rclpy.parameter import Parameter

    import rule_supervisor.supervisor_node as sn
    from rule_supervisor.registry import default_params_file

    params = tmp_path / "supervisor.yaml"
    params.write_text(default_params_file().read_text().replace(
        "    mode: rules\n", "    mode: rules\n    classifier_weights: /no/such/classifier.json\n"))
    builds = []
    real_build = sn.build_supervisor
    monkeypatch.setattr(sn, "build_supervisor", lambda mode, *a: builds.append(mode) or real_build(mode, *a))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        node = sn.SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "mode:=rules",
                                                        "-p", f"params_file:={params}"])
        assert builds == ["rules"]
        bad = node.set_parameters([Parameter("mode", value="classifier")])[0]
        assert not bad.successful and "classifier weights file /no/such/classifier.json not found" in bad.reason
        assert node.get_parameter("mode").value == "rules" and node.mode == "rules"
        node.destroy_node()

        builds.clear()
        node = sn.SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "mode:=rules"])
        assert node.set_parameters([Parameter("mode", value="classifier")])[0].successful
        # Checked on set (built, then dropped), built again when committed: before any sample.
        assert builds == ["rules", "classifier", "classifier"], "built when set, before any sample"
        assert node._next[0] == "classifier"
        assert node.set_parameters([Parameter("mode", value="rules")])[0].successful
        assert builds == ["rules", "classifier", "classifier"], "back to the unit in force: nothing to build"
        assert node._next is None
        node.destroy_node()

        # On-set only checks: a change another callback refuses leaves no switch behind (the
        # unit used to be stored by the check itself, and then taken at the next sample).
        node = sn.SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "mode:=rules"])
        from rcl_interfaces.msg import SetParametersResult
        # Run after the node's own check (rclpy calls the newest callback first).
        node._on_set_parameters_callbacks.append(lambda ps: SetParametersResult(successful=False, reason="no"))
        assert not node.set_parameters([Parameter("mode", value="classifier")])[0].successful
        assert node._next is None and node.get_parameter("mode").value == "rules"
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_a_late_answer_to_a_request_given_up_on_is_taken_as_in_force():
    """A controller that answers after the supervisor gave up has still set the variant; the
    supervisor's view of the joint's variant used to stay on the old one for good."""
    import rclpy
    from rcl_interfaces.msg import SetParametersResult
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.task import Future

    from rule_supervisor.supervisor_node import SupervisorNode, _Request
    from ros_harness import spin_until

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    gate = Future()
    asked = []
    ex = SingleThreadedExecutor(context=ctx)
    try:
        controller = rclpy.create_node("joint_1_controller", context=ctx, start_parameter_services=False)

        async def answer_late(request, response):
            asked.append(request)
            await gate
            response.result = SetParametersResult(successful=True)
            return response

        controller.create_service(SetParametersAtomically, "/joint_1_controller/set_parameters_atomically",
                                  answer_late)
        sup = SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "joints:=[joint_1]",
                                                    "-p", "service_timeout:=0.2", "-p", "max_retries:=0"])
        log = RecordingLog()
        sup.get_logger = lambda: log
        ex.add_node(controller)
        ex.add_node(sup)
        spin_until(ex, sup.param_clients["joint_1"].service_is_ready, 30, "the controller's service")
        sup.variants = {"joint_1": 2}
        req = _Request("joint_1", 1, 5)
        sup._send(req)
        sup.current = (5, [], [req])
        spin_until(ex, lambda: sup.current is None, 30, "the request to be given up")
        assert req.outcome == "timeout" and sup.variants["joint_1"] == 2
        spin_until(ex, lambda: asked, 30, "the request to reach the controller")
        gate.set_result(None)
        spin_until(ex, lambda: sup.variants["joint_1"] == 1, 30, "the late answer to be taken")
        assert any(lv == "error" and "gave up on variant 1 for /joint_1_controller after 1 attempt(s) (timeout)"
                   in text for lv, text in log.lines), log.lines
        assert any(lv == "warning" and "answered late: variant 1 was set after all" in text
                   for lv, text in log.lines), log.lines
        assert not sup.given_up and not sup.param_clients["joint_1"]._pending_requests
    finally:
        ex.shutdown(timeout_sec=0)
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("garble", ["no nets", "net without sizes", "net not a mapping",
                                    "weights of the wrong shape"])
def test_a_switch_to_a_malformed_classifier_is_refused_with_the_reason(tmp_path, garble):
    """Issue 19: a KeyError from a malformed weights file crashed the node at a run-time switch."""
    import json

    import rclpy
    from rclpy.parameter import Parameter

    import rule_supervisor.supervisor_node as sn
    from rule_supervisor.classifier import default_weights_file
    from rule_supervisor.registry import default_params_file

    doc = json.loads(default_weights_file().read_text())
    if garble == "no nets":
        del doc["nets"]
    elif garble == "net without sizes":
        del doc["nets"]["joint_1"]["sizes"]
    elif garble == "net not a mapping":
        doc["nets"]["joint_2"] = [1, 2, 3]
    else:
        doc["nets"]["joint_3"]["weights"][0] = [0.5]
    weights = tmp_path / "classifier.json"
    weights.write_text(json.dumps(doc))
    params = tmp_path / "supervisor.yaml"
    params.write_text(default_params_file().read_text().replace(
        "    mode: rules\n", f"    mode: rules\n    classifier_weights: {weights}\n"))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        node = sn.SupervisorNode(context=ctx, cli_args=["--ros-args", "-p", "mode:=rules",
                                                        "-p", f"params_file:={params}"])
        result = node.set_parameters([Parameter("mode", value="classifier")])[0]
        assert not result.successful and str(weights) in result.reason, result.reason
        assert node.get_parameter("mode").value == "rules" and node.mode == "rules"
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
