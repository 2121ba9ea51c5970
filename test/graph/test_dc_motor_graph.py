"""The DC motor plant on the lockstep graph: arm_sim with actuator:=dc_motor equals the in-process run."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from arm_graph.bag_analysis import run_log_from_bag
from arm_runtime.engine import build_controllers, run_closed_loop
from nn_controllers.registry import default_params_file
from ros_harness import NodeProcess, fresh_domain, node_processes, ros_env
from stanford_arm_sim.plant import PlantConfig
from nn_controllers.mrac import DC_MOTOR_SETTINGS
from stanford_arm_sim.scenario import load_scenario

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

JOINTS = ("joint_1", "joint_2", "joint_3")
DURATION = 0.5
# The MRAC on voltages (docs/nodes.md, arm_sim's `actuator`; nn_controllers.mrac.DC_MOTOR_SETTINGS).
MOTOR = dict(DC_MOTOR_SETTINGS)


def test_dc_motor_graph_equals_the_in_process_run(tmp_path):
    bag = tmp_path / "motor"
    # The bundled MRAC file with the motor values (with -p overrides next to --params-file the
    # file's values were the ones in force, measured).
    data = yaml.safe_load(default_params_file("mrac").read_text())
    for node in data.values():
        node["ros__parameters"].update(MOTOR)
    params = tmp_path / "mrac_dc_motor.yaml"
    params.write_text(yaml.safe_dump(data))
    env = ros_env(fresh_domain())
    common = ["-p", "control_period:=0.01"]
    with node_processes() as procs:
        rec = NodeProcess("arm_graph.recorder_node", ["-p", f"output:={bag}"], env)
        procs.append(rec)
        for joint in JOINTS:
            procs.append(NodeProcess("nn_controllers.controller_node",
                                     ["-r", f"__node:={joint}_controller", "-p", f"joint:={joint}",
                                      "-p", "controller:=mrac2", "--params-file", str(params), *common], env))
        sim = NodeProcess("stanford_arm_sim.sim_node",
                          ["-p", "scenario:=unknown_load", "-p", f"duration:={DURATION}", "-p", "actuator:=dc_motor",
                           "-p", "required_subscribers:=4", "-p", "required_command_publishers:=3", *common], env)
        procs.append(sim)
        assert sim.wait(120) == 0, sim.output
        for p in procs[1:-1]:
            assert p.stop() == 0, p.output
        assert rec.stop() == 0, rec.output
    graph = run_log_from_bag(bag)
    sc = dataclasses.replace(load_scenario("unknown_load"), duration=DURATION)
    log = run_closed_loop(sc, build_controllers("mrac2", JOINTS, 0.01, None, MOTOR), PlantConfig(actuator="dc_motor"))
    assert np.array_equal(graph.position, log.position)
    assert np.array_equal(graph.effort, log.effort)          # the voltages applied
    assert np.abs(log.effort).max() <= 40.0 and np.abs(log.effort).max() > 1.0
