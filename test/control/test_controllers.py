"""Control laws (nn_controllers): the contract every registered type meets, then PID and computed torque."""
import dataclasses
import struct

import numpy as np
import pytest

from nn_controllers.base import Controller
from nn_controllers.registry import controller_names, controller_type, register
from nn_controllers.computed_torque import ComputedTorque, ComputedTorqueConfig
from arm_runtime.engine import build_controllers, run_closed_loop
from nn_controllers.params import build_config, schema
from nn_controllers.pid import Pid, PidConfig
from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.plant import ArmSimulation, PlantConfig
from stanford_arm_sim.scenario import load_scenario, parse_scenario
from arm_interfaces.diagnostics import Diagnostics
from arm_interfaces.signals import Observation, ReferencePoint

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")


def observation(q, v, qd, vd=(0.0, 0.0, 0.0), ad=(0.0, 0.0, 0.0), k=0):
    arr = lambda x: np.array(x, dtype=float)  # noqa: E731
    ref = ReferencePoint(arr(qd), arr(vd), arr(ad))
    return Observation(k=k, t=k * T, position=arr(q), velocity=arr(v), effort=np.zeros(3),
                       reference=ref, reference_next=ref, power=True, load=False)


# -- the contract of every registered type ----------------------------------------------
def test_bundled_laws_are_registered():
    assert {"pid", "computed_torque"} <= set(controller_names())
    assert controller_names() == sorted(controller_names())


@pytest.mark.parametrize("name", controller_names())
def test_contract_builds_with_defaults_and_steps_finite(name):
    cls = controller_type(name)
    assert issubclass(cls, Controller) and cls.name == name
    assert dataclasses.is_dataclass(cls.config_type)
    for s in schema(cls.config_type):                        # every default passes its own check
        assert s.check(s.default) is None, (name, s.name)
    cfg = build_config(cls.config_type, {})
    assert cfg == cls.config_type()
    groups = [tuple(range(3))] if cls.centralized else [(0,), (1,), (2,)]
    controllers = [cls(cfg, g, 3, T) for g in groups]
    sim = ArmSimulation(load_scenario("step"))
    obs = sim.observe()
    for c in controllers:
        c.reset(obs)
    for _ in range(30):                                       # a short closed loop through the step
        obs = sim.observe()
        u = np.empty(3)
        for c, g in zip(controllers, groups):
            out = c.step(obs)
            effort = np.asarray(out.effort)
            assert effort.shape == (len(g),), (name, effort.shape)
            assert np.all(np.isfinite(effort)), name
            # A typed record of the law's declared type (the layout its node latches), which crosses
            # the wire unchanged as numbers (a NaN stays a NaN).
            d = out.diagnostics
            assert isinstance(d, Diagnostics) and dataclasses.is_dataclass(d), name
            assert type(d) is type(c).diagnostics_type, name
            back = type(d).from_numbers(d.to_numbers())
            assert [struct.pack("<d", x) for x in back.to_numbers()] == [struct.pack("<d", x) for x in d.to_numbers()], name
            assert [n for n, _ in type(d).layout()] == list(d), name
            u[list(g)] = effort
        sim.advance(u)
    assert sim.state.status == "running"


@pytest.mark.parametrize("name", controller_names())
def test_contract_joint_assignment_is_checked(name):
    cls = controller_type(name)
    cfg = cls.config_type()
    if cls.centralized:
        for subset in [(0,), (0, 1), (1, 2), (2, 1, 0)]:
            with pytest.raises(ValueError, match="centralized"):
                cls(cfg, subset, 3, T)
    else:
        for several in [(0, 1), (0, 1, 2)]:
            with pytest.raises(ValueError, match="decentralized"):
                cls(cfg, several, 3, T)
    for bad in [(), (3,), (-1,)]:
        with pytest.raises(ValueError):
            cls(cfg, bad, 3, T)


@pytest.mark.parametrize("name", controller_names())
def test_contract_engine_builds_one_node_per_joint_or_one_for_all(name):
    cls = controller_type(name)
    controllers = build_controllers(name, JOINTS, T)
    if cls.centralized:
        assert [c.joints for c in controllers] == [(0, 1, 2)]
    else:
        assert [c.joints for c in controllers] == [(0,), (1,), (2,)]
    assert all(isinstance(c, cls) and c.period == T and c.n_joints == 3 for c in controllers)


def test_unknown_controller_lists_the_known_ones():
    with pytest.raises(ValueError, match="unknown controller type 'nope'; known: .*computed_torque.*pid"):
        controller_type("nope")


def test_registering_a_name_twice_is_refused():
    with pytest.raises(ValueError, match="registered twice"):
        register(type("AnotherPid", (Pid,), {"name": "pid"}))
    assert controller_type("pid") is Pid


# -- PID --------------------------------------------------------------------------------------
def pid(joint=1, **gains):
    c = Pid(dataclasses.replace(PidConfig(), **gains), (joint,), 3, T)
    c.reset(observation([0, 0, 0], [0, 0, 0], [0, 0, 0]))
    return c


def test_pid_proportional_term():
    c = pid(kp=50.0, ki=0.0, kd=0.0)
    out = c.step(observation([0.1, 0.2, 0.3], [0.0, 5.0, 0.0], [0.0, 0.25, 9.0]))
    assert out.effort.shape == (1,)
    assert out.effort[0] == pytest.approx(50.0 * 0.05)
    assert out.diagnostics["error"] == pytest.approx(0.05)


def test_pid_derivative_term_acts_on_the_velocity_error():
    c = pid(kp=0.0, ki=0.0, kd=7.0)
    out = c.step(observation([0, 0.3, 0], [0.0, 0.4, 0.0], [0, 0.3, 0], vd=[0.0, 1.0, 0.0]))
    assert out.effort[0] == pytest.approx(7.0 * 0.6)


def test_pid_integral_term_sums_the_error_including_the_current_sample():
    c = pid(kp=0.0, ki=100.0, kd=0.0, integral_limit=10.0)
    obs = observation([0, 0.0, 0], [0, 0, 0], [0, 0.2, 0])
    efforts = [c.step(obs).effort[0] for _ in range(5)]
    np.testing.assert_allclose(efforts, [100.0 * T * 0.2 * n for n in range(1, 6)])


def test_pid_terms_add_up():
    kp, ki, kd = 30.0, 80.0, 4.0
    c, cp, ci, cd = pid(kp=kp, ki=ki, kd=kd), pid(kp=kp, ki=0.0, kd=0.0), pid(kp=0.0, ki=ki, kd=0.0), pid(
        kp=0.0, ki=0.0, kd=kd)
    rng = np.random.default_rng(3)
    for k in range(10):
        obs = observation(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), k=k)
        total = c.step(obs).effort[0]
        assert total == pytest.approx(cp.step(obs).effort[0] + ci.step(obs).effort[0] + cd.step(obs).effort[0])


def test_pid_anti_windup_clamps_the_integral():
    c = pid(kp=0.0, ki=10.0, kd=0.0, integral_limit=0.02)
    ahead = observation([0, 0, 0], [0, 0, 0], [0, 1.0, 0])            # e = +1: the integral grows by 0.01 a sample
    u = [c.step(ahead).effort[0] for _ in range(6)]
    np.testing.assert_allclose(u, [0.1, 0.2, 0.2, 0.2, 0.2, 0.2])    # held at ki * limit
    behind = observation([0, 0, 0], [0, 0, 0], [0, -1.0, 0])
    # No wound-up integral to unwind: one sample of e = -1 already brings it down.
    assert c.step(behind).effort[0] == pytest.approx(0.1)
    for _ in range(10):
        u = c.step(behind).effort[0]
    assert u == pytest.approx(-0.2)


def test_pid_reset_clears_the_integral_and_uses_only_its_joint():
    c = pid(joint=2, kp=0.0, ki=10.0, kd=0.0)
    obs = observation([5.0, 5.0, 0.0], [9.0, 9.0, 0.0], [0.0, 0.0, 0.5])
    first = c.step(obs).effort[0]
    c.step(obs)
    c.reset(obs)
    assert c.step(obs).effort[0] == first == pytest.approx(10.0 * T * 0.5)


def test_pid_reconfigure_takes_effect_at_the_next_step():
    c = pid(kp=10.0, ki=0.0, kd=0.0)
    obs = observation([0, 0, 0], [0, 0, 0], [0, 0.1, 0])
    assert c.step(obs).effort[0] == pytest.approx(1.0)
    c.reconfigure(dataclasses.replace(c.config, kp=20.0))
    assert c.step(obs).effort[0] == pytest.approx(2.0)


def test_pid_reads_per_joint_gains_from_its_parameter_file():
    import yaml

    from nn_controllers.registry import default_params_file

    controllers = build_controllers("pid", JOINTS, T)
    file = yaml.safe_load(default_params_file("pid").read_text())
    for c, joint in zip(controllers, JOINTS):
        gains = file[f"{joint}_controller"]["ros__parameters"]
        assert (c.config.kp, c.config.ki, c.config.kd) == (gains["kp"], gains["ki"], gains["kd"])
    assert len({c.config.ki for c in controllers}) > 1, "per-joint gains, not one set for all"
    override = build_controllers("pid", JOINTS, T, overrides={"kd": 1.0})
    assert [c.config.kd for c in override] == [1.0, 1.0, 1.0]


# -- computed torque --------------------------------------------------------------------------
def exact_ct(**kw):
    cfg = dataclasses.replace(ComputedTorqueConfig(), inertia_error=0.0, bias_model="measured", **kw)
    return ComputedTorque(cfg, (0, 1, 2), 3, T)


def test_exact_computed_torque_is_the_plants_inverse_dynamics(rng):
    plant = StanfordArm()
    c = exact_ct()
    for _ in range(20):
        q = plant.lower + (plant.upper - plant.lower) * rng.random(3)
        v, qd, vd, ad = (rng.normal(size=3) for _ in range(4))
        obs = observation(q, v, qd, vd, ad)
        c.reset(obs)
        u = c.step(obs).effort
        a_des = ad + c.config.kv * (vd - v) + c.config.kp * (qd - q)
        np.testing.assert_allclose(u, plant.inverse_dynamics(q, v, a_des), atol=1e-9)
        # ... so the plant's acceleration at the sample is exactly the desired one.
        np.testing.assert_allclose(plant.forward_dynamics(q, v, u), a_des, atol=1e-9)


def test_computed_torque_model_errors_are_the_documented_ones(rng):
    plant = StanfordArm()
    for _ in range(5):
        q = plant.lower + (plant.upper - plant.lower) * rng.random(3)
        v, qd, vd, ad = (rng.normal(size=3) for _ in range(4))
        obs = observation(q, v, qd, vd, ad)
        a_des = ad + 20.0 * (vd - v) + 100.0 * (qd - q)
        c = ComputedTorque(ComputedTorqueConfig(), (0, 1, 2), 3, T)   # defaults: 10 % inertia, bias on the reference
        np.testing.assert_allclose(c.step(obs).effort,
                                   1.1 * plant.mass_matrix(q) @ a_des + plant.nonlinear_effects(qd, vd), atol=1e-9)


def _ct_run(period):
    sc = parse_scenario(dict(name="smooth", duration=0.6, start=[0.0, 0.8, 0.6],
                             segments=[{"type": "quintic", "duration": 0.6, "to": [0.2, 1.0, 0.7]}]))
    cs = build_controllers("computed_torque", JOINTS, period,
                           overrides={"inertia_error": 0.0, "bias_model": "measured"})
    step = min(period, 0.0025)
    log = run_closed_loop(sc, cs, PlantConfig(control_period=period, integration_step=step))
    assert log.status == "finished"
    return np.abs(log.position - log.ref_position).max()


def test_exact_computed_torque_tracks_perfectly_up_to_the_sampling_error():
    """The only error left is the zero-order hold of the command: it vanishes linearly with T."""
    coarse, fine = _ct_run(0.01), _ct_run(0.0025)
    assert coarse < 1e-3                                   # 0.5 % of the 0.2 rad move
    assert 3.0 < coarse / fine < 5.0, (coarse, fine)
    sc = parse_scenario(dict(name="smooth", duration=0.6, start=[0.0, 0.8, 0.6],
                             segments=[{"type": "quintic", "duration": 0.6, "to": [0.2, 1.0, 0.7]}]))
    wrong = run_closed_loop(sc, build_controllers("computed_torque", JOINTS, T))
    assert np.abs(wrong.position - wrong.ref_position).max() > 1.5 * coarse   # the deliberate model error shows
