"""The rule base's thresholds are fixed from the training scenarios alone (issue 10)."""
import numpy as np
import pytest

from arm_runtime import thresholds
from rule_supervisor.registry import build_supervisor, default_params_file
from rule_supervisor.rules import RuleConfig
from arm_runtime.train_classifier import HELD_OUT
from stanford_arm_sim import scenario as scenario_module

pytestmark = pytest.mark.slow   # runs the threshold procedure (`make test-fast` leaves it out)


@pytest.fixture
def training_only(monkeypatch):
    """Only the training scenarios exist while the procedure runs: loading any other bundled
    scenario (the composite task among them) raises, and every scenario loaded is recorded."""
    files = scenario_module._scenario_files()
    allowed = set(thresholds.training_scenarios())
    loaded = []
    monkeypatch.setattr(scenario_module, "_scenario_files", lambda: {k: v for k, v in files.items() if k in allowed})
    real = scenario_module.load_scenario

    def load(name):
        loaded.append(name)
        return real(name)

    monkeypatch.setattr(thresholds, "load_scenario", load)
    return loaded


def test_the_guard_refuses_the_held_out_scenarios(training_only):
    for name in HELD_OUT:
        with pytest.raises(scenario_module.ScenarioError, match="unknown scenario"):
            scenario_module.load_scenario(name)
    assert "composite" in HELD_OUT and "composite" not in thresholds.training_scenarios()


def test_the_procedure_reads_only_the_training_scenarios(training_only):
    result = thresholds.fix(duration=0.3)     # shortened runs: the same code path
    assert set(training_only) == set(thresholds.training_scenarios())
    for j, values in result["values"].items():
        cfg = RuleConfig(**values)             # valid thresholds for every joint
        assert (cfg.y0, cfg.s0, cfg.m1, cfg.m2, cfg.m3, cfg.m4, cfg.m5) == (3.80, 1.80, 5, 18, 12, 3, 3)
        assert cfg.acc_jump > 0 and cfg.m_load == cfg.m2 and cfg.m_param == cfg.m3
    assert result["evidence"]["scenarios"] == thresholds.training_scenarios()


def test_the_bundled_file_is_what_the_procedure_writes(training_only, capsys):
    assert thresholds.main(["--check"]) == 0, capsys.readouterr().err
    assert "selection: per_joint" in default_params_file().read_text()
    assert build_supervisor("rules", ("joint_1", "joint_2", "joint_3"), 0.01).selection == "per_joint"
    common = build_supervisor("rules", ("joint_1", "joint_2", "joint_3"), 0.01, overrides={"selection": "common"})
    assert common.selection == "common"


def test_an_unwritable_output_is_one_line_and_exit_2(tmp_path, capsys):
    assert thresholds.main(["--out", str(tmp_path / "no_such_folder" / "supervisor.yaml")]) == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_discontinuities_are_told_from_smooth_changes():
    """The step's jump from rest (0.4 s), the effective-inertia motion's (0.85 s) and the start of a
    cosine (coupling_inertia at 0.2 s) are discontinuities; the learning signal's bumps are smooth."""
    found = {}
    for name in ("learning_preamble", "step", "effective_inertia", "coupling_inertia"):
        change, jump = thresholds.acceleration_changes(scenario_module.load_scenario(name), 0.01)
        big = jump & (change > 1.0)     # (the step's reference model is 0.01 rad/s^2 short of rest at its end)
        found[name] = [round((k + 1) * 0.01, 2) for k in np.nonzero(big.all(axis=1))[0]]
    assert found["learning_preamble"] == [] and found["step"] == [0.4] and found["effective_inertia"] == [0.85]
    assert found["coupling_inertia"][0] == 0.2


def test_the_bundled_file_is_the_text_plant_s_and_rule_2_fires_on_the_training_jumps():
    text = default_params_file().read_text()
    assert "Plant: the DC motors" in text and "    rule_2: jump\n" in text
    sup = build_supervisor("rules", ("joint_1", "joint_2", "joint_3"), 0.01)
    assert sup.rule_2 == "jump"
    step = scenario_module.load_scenario("step")
    change, jump = thresholds.acceleration_changes(step, 0.01)
    k = int(np.nonzero(jump.all(axis=1))[0][0])
    for i, j in enumerate(sup.joint_names):      # the step's jump is above every joint's threshold
        assert change[k, i] >= sup.configs[j].acc_jump > 0


def test_the_torque_plant_is_the_alternative(tmp_path, capsys):
    out = tmp_path / "torque.yaml"
    assert thresholds.main(["--actuator", "torque", "--out", str(out)]) == 0, capsys.readouterr().err
    text = out.read_text()
    assert "Plant: torque (an alternative reading" in text and text != default_params_file().read_text()
