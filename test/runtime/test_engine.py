"""The in-process closed loop (arm_runtime.engine) and its tracking metrics."""
import numpy as np
import pytest

from nn_controllers.base import ControlOutput, Controller
from arm_runtime.engine import build_controllers, controller_config, run_closed_loop
from stanford_arm_sim.metrics import ee_error, tracking_metrics
from nn_controllers.pid import PidConfig
from stanford_arm_sim import plant as plant_module
from stanford_arm_sim.kinematics import forward_position
from stanford_arm_sim.plant import ArmSimulation
from stanford_arm_sim.scenario import load_scenario

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")
FIELDS = ("t", "position", "velocity", "effort", "command", "ref_position", "ref_velocity", "ref_acceleration",
          "power", "load", "saturations", "limit_hits")


def pid_run(name, **kw):
    return run_closed_loop(load_scenario(name), build_controllers("pid", JOINTS, T), **kw)


@pytest.mark.parametrize("name, bound", [("parabolic", 0.03), ("power_failure", 0.03), ("effective_inertia", 0.05)])
def test_pid_tracks_a_scenario(name, bound):
    log = pid_run(name)
    sc = load_scenario(name)
    n = sc.steps(T)
    assert log.status == "finished"
    assert log.position.shape == (n + 1, 3) and log.t.shape == (n + 1,)
    assert np.all(np.isfinite(log.position)) and np.all(np.isfinite(log.command[:n]))
    m = tracking_metrics(log.t, log.position, log.ref_position, log.saturations)
    assert max(m["max_joint_error"]) < bound, m
    assert max(m["rms_joint_error"]) < bound / 2, m
    assert m["saturations"] == [0, 0, 0] and not log.limit_hits.any()
    # Tracking, not standing still: the reference moves much more than the error.
    assert np.ptp(log.ref_position, axis=0).max() > 10 * max(m["max_joint_error"])


def test_two_runs_are_equal_bit_for_bit():
    a, b = pid_run("composite"), pid_run("composite")
    for f in FIELDS:
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    assert a.status == b.status == "finished"


def test_steps_limits_the_run():
    log = pid_run("composite", steps=25)
    assert log.status == "running"
    assert log.position.shape == (26, 3) and log.t[-1] == pytest.approx(0.25)
    assert np.all(np.isfinite(log.position))
    np.testing.assert_array_equal(log.position, pid_run("composite").position[:26])
    assert pid_run("learning_preamble", steps=10_000).position.shape == (41, 3)      # capped at the scenario


def test_engine_is_the_plant_step_with_the_controllers_step():
    """The log equals a hand-written loop of observe / step / advance, bit for bit."""
    sc = load_scenario("unknown_load")
    log = run_closed_loop(sc, build_controllers("pid", JOINTS, T))
    sim = ArmSimulation(sc)
    controllers = build_controllers("pid", JOINTS, T)
    for c in controllers:
        c.reset(sim.observe())
    positions, commands = [sim.state.position.copy()], []
    while not sim.done:
        obs = sim.observe()
        u = np.concatenate([c.step(obs).effort for c in controllers])
        commands.append(u)
        sim.advance(u)
        positions.append(sim.state.position.copy())
    assert np.array(positions).tobytes() == log.position.tobytes()
    assert np.array(commands).tobytes() == log.command[:-1].tobytes()
    assert np.all(np.isnan(log.command[-1]))                         # no command at the last sample


def test_log_records_applied_efforts_and_events():
    log = pid_run("composite")
    grasp, failure = 240, 300
    assert not log.load[:grasp].any() and log.load[grasp:].all()
    np.testing.assert_array_equal(np.nonzero(~log.power)[0], np.arange(failure, failure + 4))
    # effort[k+1] is what was applied over [k, k+1): the command, or zero during the failure.
    for k in range(len(log.t) - 1):
        expect = np.zeros(3) if not log.power[k] else log.command[k]
        np.testing.assert_array_equal(log.effort[k + 1], expect)


def test_controller_returning_nan_fails_the_run():
    class Broken(Controller):
        name = "broken"
        config_type = PidConfig

        def reset(self, obs):
            pass

        def step(self, obs):
            return ControlOutput(np.array([np.nan if obs.k == 7 else 0.0]))

    controllers = [Broken(PidConfig(), (j,), 3, T) for j in range(3)]
    log = run_closed_loop(load_scenario("step"), controllers)
    assert log.status == "failed" and "sample 7" in log.message
    assert np.all(np.isfinite(log.position[:8])) and np.all(np.isnan(log.position[8:]))


def test_diverging_plant_ends_the_run(monkeypatch):
    real = plant_module.rk4_hold
    calls = []

    def breaks_at_the_fifth_step(*args, **kwargs):
        calls.append(1)
        q, v = real(*args, **kwargs)
        return (q * np.nan, v) if len(calls) == 5 else (q, v)

    monkeypatch.setattr(plant_module, "rk4_hold", breaks_at_the_fifth_step)
    log = pid_run("step")
    assert log.status == "diverged" and "sample 5" in log.message
    assert np.all(np.isfinite(log.position[:5])) and np.all(np.isnan(log.position[5:]))


def test_config_from_the_parameter_file(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n    kp: 10.0\n"
                    "joint_2_controller:\n  ros__parameters:\n    kp: 20.0\n")
    assert controller_config("pid", "joint_1_controller", path).kp == 10.0
    assert controller_config("pid", "joint_2_controller", path).kp == 20.0
    assert controller_config("pid", "joint_2_controller", path, overrides={"kp": 30.0}).kp == 30.0
    with pytest.raises(ValueError, match="minimum"):
        controller_config("pid", "joint_1_controller", path, overrides={"kp": -1.0})
    with pytest.raises(ValueError, match="unknown parameter"):
        controller_config("pid", "joint_1_controller", path, overrides={"kq": 1.0})


@pytest.mark.parametrize("name, value", [("use_sim_time", "0.0"), ("use_sim_time", "1"),
                                         ("start_type_description_service", "'true'")])
def test_a_ros_node_parameter_that_is_no_bool_is_refused(tmp_path, name, value):
    """rclpy declares both on every node as bools: another type would stop the node as it starts."""
    path = tmp_path / "p.yaml"
    path.write_text(f"/**:\n  ros__parameters:\n    {name}: {value}\n")
    with pytest.raises(ValueError, match=f"'{name}' must be true or false"):
        controller_config("pid", "joint_1_controller", path)


# -- metrics -------------------------------------------------------------------------------
def test_tracking_metrics_match_a_direct_computation(rng):
    t = np.arange(50) * T
    ref = np.array([0.0, 0.8, 0.6]) + 0.1 * np.sin(t)[:, None]
    pos = ref + rng.normal(0.0, 1e-3, ref.shape)
    pos[-3:] = np.nan                                              # a run that ended early
    m = tracking_metrics(t, pos, ref, saturations=np.array([1, 0, 2]), band=0.01)
    e = ref[:-3] - pos[:-3]
    assert m["samples"] == 47
    np.testing.assert_allclose(m["rms_joint_error"], np.sqrt(np.mean(e**2, axis=0)))
    np.testing.assert_allclose(m["max_joint_error"], np.abs(e).max(axis=0))
    ee = np.linalg.norm(forward_position(ref[:-3]) - forward_position(pos[:-3]), axis=1)
    np.testing.assert_allclose(ee, ee_error(pos[:-3], ref[:-3]))
    assert m["max_ee_error"] == pytest.approx(ee.max())
    assert m["saturations"] == [1, 0, 2]
    assert m["learning_time"] == 0.0                               # always inside the band


def test_learning_time_is_when_the_error_stays_in_the_band():
    t = np.arange(10) * T
    ref = np.tile([0.0, 0.8, 0.6], (10, 1))
    pos = ref.copy()
    pos[:4, 2] += 0.05                                            # boom 5 cm off for samples 0..3
    pos[6, 2] += 0.05                                             # and once more at sample 6
    assert tracking_metrics(t, pos, ref, band=0.01)["learning_time"] == pytest.approx(t[7])
    pos[-1, 2] += 0.05
    assert tracking_metrics(t, pos, ref, band=0.01)["learning_time"] is None
