"""The rule base's thresholds are fixed from the training scenarios alone (issue 10)."""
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
