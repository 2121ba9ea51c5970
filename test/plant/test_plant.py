"""The simulated plant (stanford_arm_sim.plant.ArmSimulation): one step, events, limits, failures."""
import dataclasses

import numpy as np
import pytest

from stanford_arm_sim import plant as plant_module
from stanford_arm_sim.arm import Payload, StanfordArm
from stanford_arm_sim.integrator import rk4_hold
from stanford_arm_sim.plant import DIVERGED, FINISHED, RUNNING, ArmSimulation, PlantConfig
from stanford_arm_sim.scenario import parse_scenario

START = [0.0, 0.8, 0.6]


def scenario(duration=0.3, events=(), start=START, **extra):
    return parse_scenario(dict(name="test", duration=duration, start=list(start),
                               segments=[{"type": "hold", "duration": duration}], events=list(events), **extra))


def hold_command(sim):
    """Gravity compensation plus a PD pull to the start: keeps the arm near the start."""
    s = sim.state
    return sim.arm.gravity(s.position) + 400.0 * (np.array(START) - s.position) - 40.0 * s.velocity


def snapshot(state):
    return (state.k, state.position.copy(), state.velocity.copy(), state.effort.copy(), state.power, state.load,
            state.saturations.copy(), state.limit_hits.copy(), state.status)


def assert_same_state(a, b):
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


# -- configuration ----------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(control_period=0.0), "control_period"),
    (dict(control_period=np.nan), "control_period"),
    (dict(integration_step=-1.0), "integration_step"),
    (dict(control_period=0.01, integration_step=0.003), "whole multiple"),
    (dict(control_period=0.001, integration_step=0.0025), "whole multiple"),
    (dict(friction=(0.0, -1.0, 0.0)), "friction"),
    (dict(friction=(0.0, np.inf, 0.0)), "friction"),
    (dict(effort_limits=(100.0, 0.0, 100.0)), "effort_limits"),
    # issue 19: unbounded work per sample
    (dict(integration_step=1e-9), "integration_step must be at least 1e-05"),
    (dict(control_period=1.0, integration_step=1e-4), "more than 1000 RK4 steps"),
    (dict(control_period=10.0, integration_step=0.01), "control_period must be 0.0001 to 1.0"),
])
def test_bad_plant_config_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PlantConfig(**kwargs).validate()


def test_effort_limits_need_one_value_per_joint():
    with pytest.raises(ValueError, match="effort_limits"):
        ArmSimulation(scenario(), PlantConfig(effort_limits=(100.0, 100.0)))


def test_initial_state_and_observation():
    # A scenario file cannot say this (parse_scenario refuses poses outside the limits);
    # the plant still clips what it is given.
    sim = ArmSimulation(dataclasses.replace(scenario(), initial_position=np.array([0.05, 0.7, 2.0])))
    s = sim.state
    assert s.k == 0 and s.status == RUNNING and s.power and not s.load and not sim.done
    np.testing.assert_array_equal(s.position, [0.05, 0.7, 1.27])      # clipped to the stroke
    np.testing.assert_array_equal(s.velocity, 0.0)
    assert sim.steps == 30 and PlantConfig().substeps == 4 and PlantConfig().period_ns == 10_000_000
    obs = sim.observe()
    np.testing.assert_array_equal(obs.reference.position, START)
    np.testing.assert_array_equal(obs.reference_next.position, START)
    obs.position[:] = 99.0                                             # the observation is a copy
    np.testing.assert_array_equal(s.position, [0.05, 0.7, 1.27])


def test_one_step_is_rk4_under_the_held_command():
    sim = ArmSimulation(scenario())
    q0, v0 = sim.state.position.copy(), sim.state.velocity.copy()
    u = np.array([3.0, 20.0, 50.0])
    sim.advance(u)
    arm = StanfordArm()
    q, v = rk4_hold(arm.model, arm.data, q0, v0, u, 0.0025, 4)
    np.testing.assert_array_equal(sim.state.position, q)
    np.testing.assert_array_equal(sim.state.velocity, v)
    np.testing.assert_array_equal(sim.state.effort, u)
    assert sim.state.k == 1
    assert sim.observe().t == pytest.approx(0.01)


# -- refused commands ---------------------------------------------------------------
@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0, -np.inf]])
def test_non_finite_command_is_refused_and_the_state_untouched(bad):
    sim = ArmSimulation(scenario())
    sim.advance(hold_command(sim))
    before = snapshot(sim.state)
    with pytest.raises(ValueError, match="non-finite"):
        sim.advance(bad)
    assert_same_state(snapshot(sim.state), before)
    assert sim.state.status == RUNNING
    sim.advance(hold_command(sim))                                     # and the run goes on
    assert sim.state.k == 2


@pytest.mark.parametrize("bad", [[0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [[0.0, 0.0, 0.0]], 0.0])
def test_wrong_size_command_is_refused(bad):
    sim = ArmSimulation(scenario())
    before = snapshot(sim.state)
    with pytest.raises(ValueError, match="3 efforts"):
        sim.advance(bad)
    assert_same_state(snapshot(sim.state), before)


def test_state_does_not_alias_the_callers_command_buffer():
    sim = ArmSimulation(scenario())
    u = np.array([1.0, 2.0, 3.0])
    sim.advance(u)
    u[:] = 99.0
    np.testing.assert_array_equal(sim.state.effort, [1.0, 2.0, 3.0])


# -- saturation and end stops ----------------------------------------------------------
def test_saturation_clips_and_counts_per_joint():
    sim = ArmSimulation(scenario())
    limit = sim.arm.effort_limit.copy()
    np.testing.assert_array_equal(limit, [200.0, 200.0, 400.0])
    for _ in range(3):
        sim.advance([1000.0, 0.0, 0.0])
    sim.advance([0.0, -250.0, -401.0])
    sim.advance(limit)                                                 # at the limit: not a saturation
    np.testing.assert_array_equal(sim.state.saturations, [3, 1, 1])
    sim2 = ArmSimulation(scenario())
    sim2.advance([1000.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim2.state.effort, [200.0, 0.0, 0.0])
    # The clipped command moves the arm exactly as the limit itself would.
    sim3 = ArmSimulation(scenario())
    sim3.advance([200.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim2.state.position, sim3.state.position)


def test_configured_effort_limits_are_used():
    sim = ArmSimulation(scenario(), PlantConfig(effort_limits=(10.0, 20.0, 30.0)))
    sim.advance([15.0, -15.0, 100.0])
    np.testing.assert_array_equal(sim.state.effort, [10.0, -15.0, 30.0])
    np.testing.assert_array_equal(sim.state.saturations, [1, 0, 1])


@pytest.mark.parametrize("push, side", [(+150.0, "upper"), (-150.0, "lower")])
def test_end_stop_clamps_the_boom_and_counts(push, side):
    sim = ArmSimulation(scenario(duration=1.0, start=[0.0, 0.0, 0.8]))  # boom vertical
    stop = getattr(sim.arm, side)[2]
    hits_seen = False
    while not sim.done:
        u = sim.arm.gravity(sim.state.position) + np.array([0.0, 0.0, push])
        u[:2] += -200.0 * sim.state.position[:2] - 20.0 * sim.state.velocity[:2]
        sim.advance(u)
        q3 = sim.state.position[2]
        assert sim.arm.lower[2] <= q3 <= sim.arm.upper[2]
        if sim.state.limit_hits[2]:
            hits_seen = True
            assert q3 == stop
            assert sim.state.velocity[2] == 0.0                        # the velocity into the stop is lost
    assert hits_seen
    assert sim.state.limit_hits[2] > 10                                # held against the stop: one per sample
    np.testing.assert_array_equal(sim.state.limit_hits[:2], 0)
    assert sim.state.status == FINISHED


# -- events -----------------------------------------------------------------------------
def test_power_failure_applies_zero_torque_for_exactly_n_samples():
    sim = ArmSimulation(scenario(events=[{"time": 0.05, "type": "power_failure", "samples": 4}]))
    power, effort, commanded = [], [], []
    while not sim.done:
        power.append(sim.state.power)
        u = hold_command(sim)
        commanded.append(u)
        if sim.state.k == 5:                                           # the failed interval is zero torque
            arm = StanfordArm()
            expect = rk4_hold(arm.model, arm.data, sim.state.position, sim.state.velocity, np.zeros(3), 0.0025, 4)
        sim.advance(u)
        if sim.state.k == 6:
            np.testing.assert_array_equal(sim.state.position, expect[0])
            np.testing.assert_array_equal(sim.state.velocity, expect[1])
        effort.append(sim.state.effort.copy())                         # applied over [k-1, k)
    off = [k for k, p in enumerate(power) if not p]
    assert off == [5, 6, 7, 8]
    zero = [k + 1 for k, e in enumerate(effort) if np.all(e == 0.0)]
    assert zero == [6, 7, 8, 9]                                        # efforts at samples 6..9: intervals 5..8
    assert all(np.any(commanded[k] != 0.0) for k in off)               # it was not the controller
    np.testing.assert_array_equal(effort[9], commanded[9])             # power back: interval 9 gets its command


def test_grasp_changes_the_dynamics_at_the_event_sample():
    grasp = [{"time": 0.05, "type": "grasp", "mass": 5.4, "side": 0.1}]
    with_load, without = ArmSimulation(scenario(events=grasp)), ArmSimulation(scenario())
    bare_gravity = without.arm.gravity(START)
    while not with_load.done:
        k = with_load.state.k
        assert with_load.state.load == (k >= 5)
        assert with_load.observe().load == (k >= 5)
        u = hold_command(without)
        with_load.advance(u)
        without.advance(u)
        same = np.array_equal(with_load.state.position, without.state.position)
        assert same == (with_load.state.k <= 5), with_load.state.k   # identical until the load acts
    expect = bare_gravity.copy()
    loaded = StanfordArm()
    loaded.attach_payload(Payload.cube(5.4, 0.1))
    np.testing.assert_array_equal(with_load.arm.gravity(START), loaded.gravity(START))
    assert with_load.arm.gravity(START)[2] - expect[2] == pytest.approx(5.4 * 9.81 * np.cos(START[1]), abs=1e-9)


def test_release_restores_the_bare_arm():
    events = [{"time": 0.05, "type": "grasp", "mass": 5.4, "side": 0.1}, {"time": 0.1, "type": "release"}]
    sim = ArmSimulation(scenario(events=events))
    bare = StanfordArm().gravity(START)
    while not sim.done:
        sim.advance(hold_command(sim))
        if sim.state.k == 7:
            assert sim.state.load
        if sim.state.k == 10:
            assert not sim.state.load
            np.testing.assert_array_equal(sim.arm.gravity(START), bare)


def test_event_at_time_zero_applies_before_the_first_step():
    sim = ArmSimulation(scenario(events=[{"time": 0.0, "type": "power_failure", "samples": 2}]))
    assert not sim.state.power and not sim.observe().power
    sim.advance([10.0, 10.0, 10.0])
    np.testing.assert_array_equal(sim.state.effort, 0.0)


# -- end of run ------------------------------------------------------------------------------
def test_finished_run_refuses_further_steps():
    sim = ArmSimulation(scenario(duration=0.05))
    for _ in range(5):
        sim.advance(hold_command(sim))
    assert sim.state.status == FINISHED and sim.done and sim.state.k == 5
    with pytest.raises(RuntimeError, match="finished"):
        sim.advance(hold_command(sim))


def test_diverging_state_ends_the_run():
    sim = ArmSimulation(scenario())
    sim.advance(hold_command(sim))
    sim.state.velocity = np.array([1e200, -1e200, 1e200])              # forced: the next step overflows
    before = (sim.state.k, sim.state.position.copy())
    sim.advance([0.0, 0.0, 0.0])
    assert sim.state.status == DIVERGED and sim.done
    assert "non-finite" in sim.state.message
    assert sim.state.k == before[0]
    np.testing.assert_array_equal(sim.state.position, before[1])      # the NaN never enters the state
    with pytest.raises(RuntimeError, match="diverged"):
        sim.advance([0.0, 0.0, 0.0])


def test_nan_produced_inside_the_integrator_ends_the_run(monkeypatch):
    sim = ArmSimulation(scenario())

    def broken(model, data, q, v, tau, h, substeps, friction=None):
        return q + np.nan, v

    monkeypatch.setattr(plant_module, "rk4_hold", broken)
    sim.advance([0.0, 0.0, 0.0])
    assert sim.state.status == DIVERGED
    assert np.all(np.isfinite(sim.state.position))
    with pytest.raises(RuntimeError):
        sim.advance([0.0, 0.0, 0.0])


def test_two_runs_are_equal_bit_for_bit():
    events = [{"time": 0.1, "type": "grasp", "mass": 5.4, "side": 0.1},
              {"time": 0.2, "type": "power_failure", "samples": 4}]
    runs = []
    for _ in range(2):
        sim = ArmSimulation(scenario(events=events), PlantConfig(friction=(1.0, 2.0, 3.0)))
        trace = []
        while not sim.done:
            sim.advance(hold_command(sim) + np.array([0.0, 0.0, 20.0 * np.sin(sim.state.k)]))
            trace.append(np.r_[sim.state.position, sim.state.velocity, sim.state.effort])
        runs.append(np.array(trace))
    assert runs[0].shape == (30, 9)
    assert runs[0].tobytes() == runs[1].tobytes()


def test_friction_setting_reaches_the_dynamics():
    smooth = ArmSimulation(scenario())
    rough = ArmSimulation(scenario(), PlantConfig(friction=(5.0, 5.0, 5.0)))
    for sim in (smooth, rough):
        sim.advance([20.0, 20.0, 80.0])
        sim.advance([20.0, 20.0, 80.0])
    assert np.all(np.abs(rough.state.velocity) < np.abs(smooth.state.velocity))


@pytest.mark.parametrize("duration, period, match", [
    (0.004, 0.01, "shorter than one control period"),
    (3600.0, 0.001, "at most 360000"),
])
def test_a_run_of_no_step_or_of_too_many_is_refused(duration, period, match):
    sc = dataclasses.replace(scenario(), duration=duration)
    with pytest.raises(ValueError, match=match):
        ArmSimulation(sc, PlantConfig(control_period=period, integration_step=period / 4))


# -- sensor noise ---------------------------------------------------------------------
NOISE = dict(position_noise=(1e-3, 2e-3, 0.0), velocity_noise=(0.1, 0.0, 0.2), noise_seed=7)


def _noisy_run(config, steps=10):
    sim = ArmSimulation(scenario(), config)
    seen, true = [], []
    for _ in range(steps):
        obs = sim.observe()
        seen.append((obs.position, obs.velocity))
        true.append((sim.state.position.copy(), sim.state.velocity.copy()))
        sim.advance(hold_command(sim))
    return sim, seen, true


def test_sensor_noise_is_off_by_default():
    assert not PlantConfig().noisy and not PlantConfig(position_noise=(0.0,) * 3).noisy
    sim, seen, true = _noisy_run(PlantConfig())
    for (q, v), (tq, tv) in zip(seen, true):
        np.testing.assert_array_equal(q, tq)
        np.testing.assert_array_equal(v, tv)


def test_sensor_noise_touches_the_observation_only():
    """The state integrates the commands as without noise; the observation is state + the seed's draws."""
    clean = ArmSimulation(scenario())
    sim, seen, true = _noisy_run(PlantConfig(**NOISE))
    z = np.random.default_rng(7).standard_normal((sim.steps + 1, 2, 3))
    for k, ((q, v), (tq, tv)) in enumerate(zip(seen, true)):
        np.testing.assert_array_equal(q, tq + z[k, 0] * NOISE["position_noise"])
        np.testing.assert_array_equal(v, tv + z[k, 1] * NOISE["velocity_noise"])
        assert q[2] == tq[2] and v[1] == tv[1]                         # zero std: that joint is exact
        assert not np.array_equal(q, tq)
        # The plant under the same commands, noise or not, follows the same state.
        np.testing.assert_array_equal(clean.state.position, tq)
        clean.advance(sim.arm.gravity(tq) + 400.0 * (np.array(START) - tq) - 40.0 * tv)


def test_sensor_noise_is_a_function_of_seed_and_sample():
    a = ArmSimulation(scenario(), PlantConfig(**NOISE))
    b = ArmSimulation(scenario(), PlantConfig(**NOISE))
    other = ArmSimulation(scenario(), PlantConfig(**dict(NOISE, noise_seed=8)))
    first = a.observe()
    np.testing.assert_array_equal(a.observe().position, first.position)   # observed twice: the same draw
    np.testing.assert_array_equal(b.observe().position, first.position)   # another simulation: the same draw
    assert not np.array_equal(other.observe().position, first.position)


@pytest.mark.parametrize("kwargs, match", [
    (dict(position_noise=(1e-3, -1e-3, 0.0)), "position_noise"),
    (dict(velocity_noise=(np.nan, 0.0, 0.0)), "velocity_noise"),
    (dict(position_noise=(1e-3,) * 3, noise_seed=-1), "noise_seed"),
    (dict(position_noise=(1e-3,) * 3, noise_seed=1.5), "noise_seed"),
])
def test_bad_sensor_noise_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PlantConfig(**kwargs).validate()


def test_sensor_noise_needs_one_value_per_joint():
    with pytest.raises(ValueError, match="position_noise needs 3"):
        ArmSimulation(scenario(), PlantConfig(position_noise=(1e-3, 1e-3)))


def test_the_common_case_tests_on_floats_agree_with_numpy():
    """advance()'s one-test checks (command within its limits; state inside the joint limits) on floats
    give numpy's answer, NaN and infinities included."""
    from stanford_arm_sim.plant import _inside, _within
    rng = np.random.default_rng(4)
    specials = [np.nan, np.inf, -np.inf, -0.0, 0.0, 1e308]
    for _ in range(2000):
        x = rng.normal(0, 2, 3)
        x[rng.integers(0, 3)] = rng.choice(specials + [float(x[0])] * 6)
        lo, hi = -np.abs(rng.normal(0, 2, 3)), np.abs(rng.normal(0, 2, 3))
        assert _within(x.tolist(), hi.tolist()) == bool((np.abs(x) <= hi).all())
        assert _inside(x.tolist(), lo.tolist(), hi.tolist()) == bool(((lo <= x) & (x <= hi)).all())
