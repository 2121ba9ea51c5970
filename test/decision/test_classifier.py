"""The NN classifier that replaces the rule base (rule_supervisor.classifier), its weights file and training command."""
import json
import math

import numpy as np
import pytest

from arm_runtime.engine import build_controllers, run_closed_loop
from arm_runtime import train_classifier as tc
from rule_supervisor.base import Decision
from rule_supervisor.classifier import (SIZES, ClassifierSupervisor, default_weights_file, feature_names, features,
                                        load_document)
from arm_networks.mlp import Mlp
from rule_supervisor.registry import build_supervisor, supervisor_names, supervisor_type
from stanford_arm_sim.scenario import load_scenario
from arm_interfaces.signals import Observation, ReferencePoint

JOINTS = ("joint_1", "joint_2", "joint_3")
T = 0.01


def obs(k=0, pos=(0.1, 0.9, 0.6), vel=(0.2, -0.1, 0.05), acc=(1.0, -2.0, 0.5), power=True, load=False):
    z = np.zeros(3)
    nxt = ReferencePoint(np.array(pos, float), np.array(vel, float), np.array(acc, float))
    return Observation(k=k, t=k * T, position=z, velocity=z, effort=z, reference=ReferencePoint(z, z, z),
                       reference_next=nxt, power=power, load=load)


def constant_net(value):
    """An 11-11-20-1 net whose output is ``value`` whatever the input (zero weights, output bias)."""
    net = Mlp.create(SIZES, seed=0)
    weights = [np.zeros_like(w) for w in net.weights]
    biases = [np.zeros_like(b) for b in net.biases]
    biases[-1][:] = value
    return net.with_params(weights, biases)


@pytest.fixture(scope="module")
def bundled():
    return ClassifierSupervisor.from_file()


# -- decisions on constructed inputs ----------------------------------------------------
def test_features_are_the_reference_at_k_plus_1_then_power_and_load():
    x = features(obs(power=False, load=True))
    assert x.shape == (11,)
    assert x.tolist() == [0.1, 0.9, 0.6, 0.2, -0.1, 0.05, 1.0, -2.0, 0.5, 0.0, 1.0]
    assert features(obs())[-2:].tolist() == [1.0, 0.0]
    assert len(feature_names()) == 11 and feature_names()[-2:] == ["power", "load"]


def test_threshold_decides_between_control_1_and_2():
    cls = ClassifierSupervisor({"joint_1": constant_net(1.2), "joint_2": constant_net(1.5),
                                "joint_3": constant_net(1.9)})
    cls.reset(obs(), dict.fromkeys(JOINTS, 2))
    out = cls.decide(obs(), {})
    assert [type(d) for d in out] == [Decision] * 3
    assert [d.joint for d in out] == list(JOINTS)
    assert [d.variant for d in out] == [1, 2, 2]          # < 1.5 -> control 1; exactly 1.5 -> control 2
    assert {d.source for d in out} == {"classifier"}
    assert [d.score for d in out] == [1.2, 1.5, 1.9]
    # another threshold moves the boundary
    cls = ClassifierSupervisor({"joint_1": constant_net(1.2)}, threshold=1.1)
    cls.reset(obs(), {"joint_1": 1})
    assert cls.decide(obs(), {})[0].variant == 2


def test_common_selection_is_control_1_for_all_when_any_joint_asks_for_it():
    """Sec. 3.5.4 (OCR line 4085): "all three joints were required to make the same selection", as the
    rule base's common selection: control 1 if any joint's net asks for it, else control 2."""
    nets = {"joint_1": constant_net(1.9), "joint_2": constant_net(1.2), "joint_3": constant_net(1.7)}
    common = ClassifierSupervisor(nets, selection="common")
    common.reset(obs(), dict.fromkeys(JOINTS, 2))
    out = common.decide(obs(), {})
    assert [d.variant for d in out] == [1, 1, 1] and [d.score for d in out] == [1.9, 1.2, 1.7]
    assert {d.source for d in out} == {"classifier (joint_2)"}
    per_joint = ClassifierSupervisor(nets)
    per_joint.reset(obs(), dict.fromkeys(JOINTS, 2))
    assert per_joint.selection == "per_joint" and [d.variant for d in per_joint.decide(obs(), {})] == [2, 1, 2]
    calm = ClassifierSupervisor({j: constant_net(1.8) for j in JOINTS}, selection="common")
    calm.reset(obs(), dict.fromkeys(JOINTS, 1))
    assert [d.variant for d in calm.decide(obs(), {})] == [2, 2, 2]
    with pytest.raises(ValueError, match="selection must be one of per_joint, common"):
        ClassifierSupervisor(nets, selection="majority")
    built = build_supervisor("classifier", JOINTS, T, overrides={"selection": "common"})
    assert built.selection == "common"


def test_scores_are_the_nets_outputs(bundled):
    nets = {j: Mlp.create(SIZES, seed=i + 3) for i, j in enumerate(JOINTS)}
    cls = ClassifierSupervisor(nets)
    rng = np.random.default_rng(1)
    X = rng.uniform(-2, 2, size=(50, 11))
    S = cls.scores(X)
    assert S.shape == (50, 3)
    expected = np.column_stack([nets[j].forward(X)[:, 0] for j in JOINTS])
    np.testing.assert_allclose(S, expected, rtol=0, atol=1e-12)
    # a batch row and the single-sample call agree bit for bit (the engine and the agreement numbers)
    assert all((cls.scores(x) == S[i]).all() for i, x in enumerate(X))
    o = obs()
    cls.reset(o, dict.fromkeys(JOINTS, 2))
    scores = [d.score for d in cls.decide(o, {})]
    np.testing.assert_allclose(scores, [nets[j].forward(features(o))[0] for j in JOINTS], rtol=0, atol=1e-12)
    # the bundled nets too
    Xb = X[:5]
    np.testing.assert_allclose(bundled.scores(Xb), np.column_stack([bundled.nets[j].forward(Xb)[:, 0] for j in JOINTS]),
                               rtol=0, atol=1e-12)


def test_non_finite_score_keeps_the_variant_in_force():
    cls = ClassifierSupervisor({"joint_1": Mlp.create(SIZES, seed=0)})
    cls.reset(obs(), {"joint_1": 1})
    (d,) = cls.decide(obs(pos=(math.nan, 0.9, 0.6)), {})
    assert math.isnan(d.score) and d.variant == 1 and d.source == "classifier"


def test_bad_construction_is_refused():
    with pytest.raises(ValueError, match="11 inputs"):
        ClassifierSupervisor({"joint_1": Mlp.create((10, 4, 1), seed=0)})
    with pytest.raises(ValueError, match="threshold"):
        ClassifierSupervisor({"joint_1": constant_net(1.0)}, threshold=math.nan)
    with pytest.raises(ValueError, match="at least one joint"):
        ClassifierSupervisor({})
    cls = ClassifierSupervisor({"joint_1": constant_net(1.0)})
    with pytest.raises(RuntimeError, match="before reset"):
        cls.decide(obs(), {})
    with pytest.raises(ValueError, match="no start variant"):
        cls.reset(obs(), {"joint_2": 1})


# -- the bundled weights --------------------------------------------------------------
def test_loads_the_packaged_weights(bundled):
    doc = load_document()
    assert default_weights_file().name == "classifier.json"
    assert bundled.joint_names == JOINTS
    assert all(n.sizes == SIZES for n in bundled.nets.values())
    assert bundled.threshold == doc["threshold"] == 1.5
    assert doc["inputs"] == feature_names(JOINTS)
    assert all(Mlp.from_dict(doc["nets"][j]) == bundled.nets[j] for j in JOINTS)


def test_committed_provenance_is_the_default_command():
    doc = load_document()
    d = tc.DEFAULTS
    assert doc["command"] == "arm_train_classifier"
    assert (doc["training"]["algorithm"], doc["training"]["seed"], doc["training"]["epochs"]) == \
        (d["algorithm"], d["seed"], d["epochs"])
    assert doc["training"]["settings"] == tc.settings_of(d)
    assert [s["scenario"] for s in doc["data"]["training_scenarios"]] == [s for s, _ in tc.TRAINING]
    assert doc["data"]["held_out_scenarios"] == list(tc.HELD_OUT)
    assert {"composite", "mismatched_start"} <= set(tc.HELD_OUT)
    assert not set(tc.HELD_OUT) & {s for s, _ in tc.TRAINING}
    assert len(doc["data"]["training_sha256"]) == 64
    for which in ("training", "held_out"):
        a = doc["agreement"][which]
        assert set(a["per_joint"]) == set(JOINTS) and 0 <= a["overall"]["agreement"] <= 1


def test_the_teacher_runs_on_the_text_plant_and_rule_2_fires_in_the_training_set():
    """Table 3.1's "robustness to discontinuities" row has teacher samples: Rule 2 (the prose, any
    acceleration jump) decides on the step's jump from rest, on the text's plant (the DC motors)."""
    doc = load_document()
    assert doc["data"]["plant"].startswith("DC motors") and tc.DEFAULTS["actuator"] == "dc_motor"
    sources = doc["data"]["teacher_sources"]
    training = [s["scenario"] for s in doc["data"]["training_scenarios"]]
    assert sources["step"].get("rule 2", 0) > 0 and sources["effective_inertia"].get("rule 2", 0) > 0
    assert sum(sources[s].get("rule 2", 0) for s in training) >= 3 * 18
    part = tc.collect("step")
    assert sum(src == "rule 2" for row in part.sources for src in row) == sources["step"]["rule 2"]


def test_the_torque_plant_is_the_declared_alternative():
    config = tc.config_from(actuator="torque")
    assert tc._command(config, "torque.yaml") == "arm_train_classifier --actuator torque --thresholds torque.yaml"
    assert tc.teacher_plant("torque").actuator == "torque" and tc.teacher_plant().actuator == "dc_motor"
    assert tc.build_parser().parse_args([]).actuator == "dc_motor"


@pytest.mark.slow
def test_committed_file_is_reproduced_by_the_documented_command(capsys):
    # The full default regeneration (data set from the rule base, RLS training): a few seconds.
    assert tc.main(["--check", "--quiet"]) == 0, capsys.readouterr().err


@pytest.mark.slow
def test_training_is_byte_for_byte_deterministic_and_check_detects_a_change(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert tc.main(["--epochs", "1", "--out", str(out), "--quiet"]) == 0
    first = out.read_bytes()
    assert tc.main(["--epochs", "1", "--out", str(out), "--quiet", "--check"]) == 0
    doc = json.loads(first)
    assert doc["command"] == "arm_train_classifier --epochs 1" and doc["training"]["epochs"] == 1
    assert "NaN" not in first.decode() and first.endswith(b"\n")
    doc["threshold"] = 1.4
    out.write_text(tc.render(doc))
    capsys.readouterr()
    assert tc.main(["--epochs", "1", "--out", str(out), "--quiet", "--check"]) == 1
    assert "threshold" in capsys.readouterr().err


# -- agreement --------------------------------------------------------------------------
@pytest.mark.slow
def test_agreement_on_a_small_data_set_is_above_chance():
    parts = [tc.collect("step"), tc.collect("unknown_load")]
    X, Y = tc.stack(parts)
    nets, records = tc.train_nets(X, Y, tc.config_from(epochs=5), progress=False)
    cls = ClassifierSupervisor(nets)
    a = tc.agreement(cls, parts)
    overall = a["overall"]
    assert overall["agreement"] > overall["always_control_2"]
    assert overall["kappa"] > 0.3 and overall["balanced_accuracy"] > 0.6
    assert all(r["rejected_samples"] == 0 and len(r["mse_curve"]) == 6 for r in records.values())
    assert all(r["mse_curve"][-1] < r["mse_curve"][0] for r in records.values())


def test_agreement_statistics():
    s = tc.agreement_stats(np.array([1, 2, 2, 2]), np.array([1, 1, 2, 2]))
    assert s["agreement"] == 0.75 and s["always_control_2"] == 0.5
    assert s["recall_control_1"] == 0.5 and s["recall_control_2"] == 1.0
    assert s["kappa"] == pytest.approx(0.5)
    assert tc.agreement_stats(np.array([2, 2]), np.array([2, 2]))["recall_control_1"] is None


# -- registry and the engine ------------------------------------------------------------
def test_registry_builds_it_from_the_supervisor_parameter_file(tmp_path):
    assert "classifier" in supervisor_names()
    assert supervisor_type("classifier") is ClassifierSupervisor
    sup = build_supervisor("classifier", JOINTS, T)       # the bundled supervisor.yaml (rule values ignored)
    assert isinstance(sup, ClassifierSupervisor) and sup.joint_names == JOINTS and sup.threshold == 1.5
    values = {"mode": "classifier", "joint_1.y0": 3.8, "classifier_threshold": 1.3}
    assert ClassifierSupervisor.from_parameters(JOINTS, T, values).threshold == 1.3
    with pytest.raises(ValueError, match="not found"):
        ClassifierSupervisor.from_parameters(JOINTS, T, {"classifier_weights": str(tmp_path / "none.json")})
    with pytest.raises(ValueError, match="no net for joint"):
        ClassifierSupervisor.from_parameters(("joint_1", "joint_9"), T, {})


def supervised_run(scenario="composite"):
    return run_closed_loop(load_scenario(scenario), build_controllers("mrac2", JOINTS, T),
                           supervisor=build_supervisor("classifier", JOINTS, T))


def test_supervised_run_with_the_classifier_is_deterministic():
    a, b = supervised_run(), supervised_run()
    assert a.status == "finished"
    for f in ("position", "velocity", "command", "variant"):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    assert a.decisions == b.decisions
    assert len(a.decisions) == 3 * (len(a.t) - 1)
    assert {src for *_, src, _ in a.decisions} == {"classifier"}
    index = {j: i for i, j in enumerate(JOINTS)}
    for k, joint, variant, _, score in a.decisions:
        assert math.isfinite(score) and variant == (1 if score < 1.5 else 2)
        assert a.variant[k + 1, index[joint]] == variant        # decided on k, in force from k+1
    assert set(a.variant[:-1].ravel()) == {1, 2}
