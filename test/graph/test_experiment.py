"""The ``arm_experiment`` command: files per run, bit-exact CSV, metrics, summary, exit codes."""
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from nn_controllers import registry
from nn_controllers.base import ControlOutput, Controller
from arm_graph.experiment import main, run_one, write_run
from stanford_arm_sim.metrics import tracking_metrics
from arm_graph.run_io import JOINT_FIELDS, read_run_csv, run_columns
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import load_scenario

pytestmark = pytest.mark.slow   # runs arm_experiment end to end (`make test-fast` leaves it out)

SCENARIOS = ("step", "power_failure")
CONTROLLERS = ("pid", "computed_torque")
RUN_FILES = ("run.csv", "metrics.json", "plot.png")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A 2 scenario x 2 controller batch of 0.3 s runs: (exit code, output folder)."""
    out = tmp_path_factory.mktemp("batch")
    code = main(["--scenario", *SCENARIOS, "--controller", *CONTROLLERS, "--out", str(out),
                 "--duration", "0.3", "--drop-late-events", "--quiet"])
    return code, out


def test_batch_writes_every_file(batch):
    code, out = batch
    assert code == 0
    for s in SCENARIOS:
        assert (out / s / "comparison.png").stat().st_size > 0
        for c in CONTROLLERS:
            for name in RUN_FILES:
                assert (out / s / c / name).stat().st_size > 0, f"{s}/{c}/{name}"
    assert (out / "summary.csv").read_text().count("\n") == 1 + len(SCENARIOS) * len(CONTROLLERS)
    table = (out / "summary.md").read_text()
    for s in SCENARIOS:
        for c in CONTROLLERS:
            assert f"| {s} | {c} |" in table


def test_table_printed_to_stdout(tmp_path, capsys):
    assert main(["--scenario", "step", "--controller", "pid", "--out", str(tmp_path), "--duration", "0.05"]) == 0
    stdout = capsys.readouterr().out
    assert stdout == (tmp_path / "summary.md").read_text().split("\n\n", 1)[1]
    assert "| step | pid |" in stdout


def test_csv_round_trip_is_bit_exact(tmp_path):
    log = run_one("power_failure", "pid", duration=0.9)
    write_run(log, tmp_path, "power_failure", "pid")
    data = read_run_csv(tmp_path / "run.csv")
    assert list(data) == run_columns(log.joint_names)
    np.testing.assert_array_equal(data["k"], np.arange(len(log.t)))
    assert data["t"].dtype == np.float64 and data["t"].tobytes() == log.t.tobytes()
    np.testing.assert_array_equal(data["power"], log.power)
    np.testing.assert_array_equal(data["load"], log.load)
    assert not data["power"].all(), "the 0.8 s power failure is inside the run"
    for i, j in enumerate(log.joint_names):
        for prefix, attr in JOINT_FIELDS:
            column, expected = data[f"{prefix}_{j}"], getattr(log, attr)[:, i]
            # Same bytes, not just equal values: -0.0 and every last bit must survive.
            finite = np.isfinite(expected)
            assert column.dtype == np.float64
            np.testing.assert_array_equal(np.isfinite(column), finite, err_msg=f"{prefix}_{j}")
            assert column[finite].tobytes() == expected[finite].tobytes(), f"{prefix}_{j}"
        assert np.isnan(data[f"command_{j}"][-1]), "no command at the final sample"


def test_metrics_json_equals_recomputation(batch):
    _, out = batch
    scenario = load_scenario("step")
    for c in CONTROLLERS:
        metrics = json.loads((out / "step" / c / "metrics.json").read_text())
        data = read_run_csv(out / "step" / c / "run.csv")
        names = metrics["joint_names"]
        position = np.column_stack([data[f"q_{j}"] for j in names])
        reference = np.column_stack([data[f"ref_q_{j}"] for j in names])
        expected = tracking_metrics(data["t"], position, reference, metrics["saturations"], band=0.005)
        for key, value in expected.items():
            assert metrics[key] == value, key
        assert (metrics["scenario"], metrics["controller"], metrics["status"]) == ("step", c, "finished")
        assert metrics["duration"] == 0.3 and metrics["steps"] == metrics["planned_steps"] == 30
        assert metrics["wall_time"] > 0 and len(metrics["limit_hits"]) == len(names)
        assert scenario.duration != 0.3, "the override, not the scenario's own duration"


def test_duration_changes_the_number_of_rows(tmp_path):
    rows = {}
    for duration in ("0.1", "0.25"):
        out = tmp_path / duration
        assert main(["--scenario", "step", "--controller", "pid", "--out", str(out),
                     "--duration", duration, "--quiet"]) == 0
        rows[duration] = len(read_run_csv(out / "step" / "pid" / "run.csv")["k"])
    assert rows == {"0.1": 11, "0.25": 26}


@pytest.mark.parametrize("argv, needle", [
    (["--scenario", "no_such_scenario", "--controller", "pid"], "unknown scenario 'no_such_scenario'"),
    (["--scenario", "step", "--controller", "no_such_law"], "unknown controller type 'no_such_law'"),
    (["--scenario", "step", "--controller", "pid", "--duration", "-1"], "--duration"),
    (["--scenario", "step", "--controller", "pid", "--duration", "abc"], "--duration"),
    (["--scenario", "step", "--controller", "pid", "--control-period", "0.01", "--integration-step", "0.003"],
     "whole multiple"),
    (["--scenario", "step", "--controller", "pid", "--params-file", "/nonexistent/params.yaml"], "not found"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and needle in captured.err, captured.err
    assert not (out / "summary.csv").exists()


def test_bad_params_file_value_exits_2(tmp_path, capsys):
    params = tmp_path / "pid.yaml"
    params.write_text("/**:\n  ros__parameters:\n    kp: -5.0\n")
    assert main(["--scenario", "step", "--controller", "pid", "--params-file", str(params),
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kp" in err


def test_params_file_overrides_the_gains(tmp_path):
    params = tmp_path / "pid.yaml"
    params.write_text("/**:\n  ros__parameters:\n    kp: 10.0\n    ki: 0.0\n    kd: 1.0\n")
    bundled = run_one("step", "pid", duration=0.2)
    soft = run_one("step", "pid", params_file=params, duration=0.2)
    assert not np.array_equal(bundled.command[:-1], soft.command[:-1])


@dataclass(frozen=True)
class _NoConfig:
    pass


class _NanLaw(Controller):
    """A broken law: a finite command at sample 0, then NaN."""

    name = "nan_law"
    config_type = _NoConfig

    def reset(self, obs):
        pass

    def step(self, obs):
        return ControlOutput(np.array([0.0 if obs.k == 0 else np.nan]))


def test_failed_run_is_reported_and_exits_1(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(registry.REGISTRY, _NanLaw.name, _NanLaw)
    code = main(["--scenario", "step", "--controller", "pid", "nan_law", "--out", str(tmp_path),
                 "--duration", "0.1", "--quiet"])
    assert code == 1
    metrics = json.loads((tmp_path / "step" / "nan_law" / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["steps"] == 1 and "non-finite" in metrics["message"]
    table = (tmp_path / "summary.md").read_text()
    assert "| step | pid |" in table and "failed: controller returned non-finite effort" in table
    data = read_run_csv(tmp_path / "step" / "nan_law" / "run.csv")
    assert np.isnan(data["q_joint_1"][2:]).all() and np.isfinite(data["q_joint_1"][:2]).all()


def test_plant_config_options_reach_the_plant(tmp_path):
    assert main(["--scenario", "step", "--controller", "pid", "--out", str(tmp_path), "--duration", "0.1",
                 "--control-period", "0.005", "--integration-step", "0.001", "--quiet"]) == 0
    data = read_run_csv(tmp_path / "step" / "pid" / "run.csv")
    assert len(data["k"]) == 21 and data["t"][1] == 0.005
    log = run_one("step", "pid", PlantConfig(control_period=0.005, integration_step=0.001), duration=0.1)
    assert data["q_joint_2"].tobytes() == log.position[:, 1].tobytes()


def test_installed_entry_point(tmp_path):
    exe = Path(sys.executable).parent / "arm_experiment"
    if not exe.exists():
        pytest.skip(f"{exe} is not installed (pip install -e .)")
    done = subprocess.run([str(exe), "--scenario", "learning_preamble", "--controller", "pid", "--out",
                           str(tmp_path), "--duration", "0.05"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "| learning_preamble | pid |" in done.stdout
    assert (tmp_path / "learning_preamble" / "pid" / "run.csv").exists()


BAD_FILES = {
    "short.yaml": "name: short\nduration: 0.004\nstart: [0.0, 0.8, 0.6]\nsegments: [{type: hold, duration: 0.004}]\n",
    "broken.yaml": "/**:\n  ros__parameters:\n    kp: [unclosed\n",
    "big.yaml": "name: big\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\npreamble: {duration: 0.2, amplitude: big}\n"
                "segments: [{type: hold, duration: 0.8}]\n",
    "blank.yaml": "name: blank\ndescription: ' '\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\n"
                  "segments: [{type: hold, duration: 1.0}]\n",
    "far.yaml": "name: far\nduration: 1.0\nstart: [0.0, 0.8, 2.0]\nsegments: [{type: hold, duration: 1.0}]\n",
}
SAME_CHECKS = [
    (["--scenario", "{short.yaml}", "--controller", "pid"], "shorter than one control period"),
    (["--scenario", "step", "--controller", "pid", "--params-file", "{broken.yaml}"], "not valid YAML"),
    (["--scenario", "step", "--controller", "mrac2", "--duration", "0.2", "--change", "20:joint_1:variant=1"],
     "sample 20 is outside the run of step (samples 0..19)"),
    (["--scenario", "step", "--controller", "computed_torque", "--supervisor", "rules"], "no variant parameter"),
    # Each scenario message names the file and the key (a traceback or a bare conversion error before).
    (["--scenario", "{big.yaml}", "--controller", "pid"], "big.yaml: preamble amplitude must be"),
    (["--scenario", "{blank.yaml}", "--controller", "pid"], "blank.yaml: description must be a non-blank line"),
    (["--scenario", "{latin1.yaml}", "--controller", "pid"], "latin1.yaml: not UTF-8"),
    (["--scenario", "{far.yaml}", "--controller", "pid"], "far.yaml: start: joint_3 = 2 m is above its upper limit 1.27 m"),
    # finite, but its number of steps is not (an OverflowError traceback)
    (["--scenario", "step", "--controller", "pid", "--duration", "1e308"], "duration must be at most 3600 s"),
]


@pytest.mark.parametrize("argv, needle", SAME_CHECKS, ids=[" ".join(a) for a, _ in SAME_CHECKS])
def test_the_same_checks_as_arm_launch_exit_2(tmp_path, capsys, argv, needle):
    files = {}
    for name, text in BAD_FILES.items():
        (tmp_path / name).write_text(text)
        files[name] = str(tmp_path / name)
    (tmp_path / "latin1.yaml").write_bytes(b"name: caf\xe9\nduration: 1.0\n")
    files["latin1.yaml"] = str(tmp_path / "latin1.yaml")
    argv = [files[a[1:-1]] if a.startswith("{") else a for a in argv]
    assert main(argv + ["--out", str(tmp_path / "out"), "--quiet"]) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "out").exists()


def test_a_duration_that_cuts_off_events_is_refused_unless_they_are_dropped(tmp_path, capsys):
    argv = ["--scenario", "unknown_load", "--controller", "pid", "--duration", "0.3", "--quiet",
            "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == ("arm_experiment: error: --duration 0.3 ends unknown_load before grasp at 0.6 s; give a "
                   "--duration of at least 0.6 s, or --drop-late-events to run it without that event\n")
    assert not (tmp_path / "out").exists()
    assert main([*argv, "--drop-late-events"]) == 0
    err = capsys.readouterr().err
    assert ("note: --duration 0.3 ends unknown_load before grasp at 0.6 s; that event does not happen "
            "(--drop-late-events)") in err
    assert main([*argv[:5], "0.6", *argv[6:]]) == 0     # an event at the last instant is reached
