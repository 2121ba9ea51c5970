"""Beyond the dissertation: a classifier given the rule base's state copies its decisions (issue 10)."""
import numpy as np
import pytest

from arm_runtime.engine import build_controllers, run_closed_loop
from rule_supervisor import state_classifier as sc
from rule_supervisor.registry import build_supervisor
from rule_supervisor.rules import RuleBase, RuleConfig
from arm_runtime.train_classifier import agreement_stats
from stanford_arm_sim.scenario import load_scenario

JOINTS = ("joint_1", "joint_2", "joint_3")
T = 0.01


def test_features_are_the_rule_state():
    cfg = RuleConfig()
    rules = RuleBase({"joint_1": cfg})
    from arm_interfaces.signals import Observation, ReferencePoint
    z = np.zeros(3)

    def obs(k, a, a_next):
        return Observation(k=k, t=k * T, position=z, velocity=z, effort=z,
                           reference=ReferencePoint(z, z, np.full(3, a)),
                           reference_next=ReferencePoint(z, z, np.full(3, a_next)), power=True, load=False)

    rules.reset(obs(0, 1.0, 1.0), {"joint_1": 2})
    diag = {"variant": 2, "a1": 1.0, "b0": 2e-3, "prediction_error": 0.0, "s": 0.01}
    for k in range(10):
        RuleBase._observe(obs(k, 1.0, 1.0), 0, cfg, rules.state["joint_1"], diag)
    x = sc.state_features(10, cfg, rules.state["joint_1"])
    assert len(x) == len(sc.FEATURES) and x[0] == 2.0 and x[1] == 2.0 and x[2] < 0   # no Rule 2 window
    RuleBase._observe(obs(10, 30.0, -30.0), 0, cfg, rules.state["joint_1"], diag)     # a jump through zero
    x = sc.state_features(11, cfg, rules.state["joint_1"])
    assert x[2] == pytest.approx(cfg.m2 / cfg.m2)                                     # Rule 2's window open


@pytest.mark.slow
def test_nets_on_the_rule_state_copy_the_rule_base():
    data = []
    for name in ("step", "power_failure"):
        teacher = sc.FeatureTeacher(build_supervisor("rules", JOINTS, T), build_supervisor("rules", JOINTS, T))
        run_closed_loop(load_scenario(name), build_controllers("mrac2", JOINTS, T), supervisor=teacher)
        data.append((np.array(teacher.x), np.array(teacher.y)))
    X, Y = data[0]
    nets = sc.train(X, Y, JOINTS, epochs=10)
    Xh, Yh = data[1]                                  # a motion the nets did not see: the power failure
    stats = agreement_stats(sc.classify(nets, Xh, JOINTS), Yh)
    assert stats["agreement"] > stats["always_control_2"]
    # In the loop it decides every joint, from the same state the teacher kept.
    unit = sc.StateClassifierSupervisor(build_supervisor("rules", JOINTS, T), nets)
    log = run_closed_loop(load_scenario("step"), build_controllers("mrac2", JOINTS, T), supervisor=unit)
    assert log.status == "finished" and all(src == "state classifier" for _, _, _, src, _ in log.decisions)
    with pytest.raises(ValueError, match="per-joint"):
        sc.StateClassifierSupervisor(build_supervisor("rules", JOINTS, T, overrides={"selection": "common"}), nets)
