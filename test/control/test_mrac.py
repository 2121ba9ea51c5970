"""Decentralized MRAC (nn_controllers.mrac, .subsystem_models): models, control law, switching, faults."""
import dataclasses
import math
import warnings

import numpy as np
import pytest

from nn_controllers.registry import controller_type
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.urdf import DEFAULT_EFFORT_LIMITS
from stanford_arm_sim.metrics import tracking_metrics
from nn_controllers.mrac import Mrac, MracConfig, floor_b0
from arm_interfaces.param_file import node_parameters
from nn_controllers.registry import default_params_file
from nn_controllers.params import build_config, schema
from nn_controllers.subsystem_models import History, regressor, subsystem_model
from stanford_arm_sim.plant import ArmSimulation
from stanford_arm_sim.scenario import load_scenario
from arm_interfaces.signals import Observation, ReferencePoint

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")
SIZES = {1: 11, 2: 3, 3: 7}


def mrac(joint=0, **values):
    return Mrac(dataclasses.replace(MracConfig(), **values), (joint,), 3, T)


def obs_at(k, q, v, effort, yr, vr_next, i):
    """An observation whose reference is (yr, vr_next) on joint i, zero on the others."""
    ref, nxt = np.zeros(3), np.zeros(3)
    ref[i], nxt[i] = yr, vr_next
    z = np.zeros(3)
    return Observation(k=k, t=k * T, position=np.array(q, dtype=float), velocity=np.array(v, dtype=float),
                       effort=np.array(effort, dtype=float), reference=ReferencePoint(ref, z, z),
                       reference_next=ReferencePoint(z, nxt, z), power=True, load=False)


# -- subsystem models ----------------------------------------------------------------------
@pytest.mark.parametrize("variant", [1, 2, 3])
@pytest.mark.parametrize("joint", [0, 1, 2])
def test_each_model_has_its_stated_parameter_count(variant, joint):
    model = subsystem_model(variant, joint)
    h = History(3)
    h.push([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    assert model.size == SIZES[variant] == len(regressor(variant, joint, h))
    assert model.names[:2] == ("b0", "a1")
    assert (model.constant is None) == (variant == 1)


def test_regressors_hold_the_signals_of_3_2_to_3_4():
    h = History(3)
    for k in range(4):
        h.push([10.0 * k + 1, 10.0 * k + 2, 10.0 * k + 3], [k + 0.1, k + 0.2, k + 0.3])
    # Newest sample k = 3: positions 31 32 33, before 21 22 23, 11 12 13; velocities 3.x, 2.x.
    np.testing.assert_allclose(regressor(1, 0, h, u=7.0),
                               [7.0, 3.1, 31, 21, 11, 32, 22, 12, 33, 23, 13])
    np.testing.assert_allclose(regressor(2, 1, h, u=7.0), [7.0, 3.2, 1.0])
    np.testing.assert_allclose(regressor(3, 0, h, u=7.0), [7.0, 3.1, 3.2, 2.2, 3.3, 2.3, 1.0])
    np.testing.assert_allclose(regressor(3, 2, h, u=7.0), [7.0, 3.3, 3.1, 2.1, 3.2, 2.2, 1.0])
    assert subsystem_model(3, 0).names == ("b0", "a1", "c20", "c21", "c30", "c31", "V")
    for bad in (0, 4):
        with pytest.raises(ValueError, match="variant must be 1, 2 or 3"):
            subsystem_model(bad, 0)
        with pytest.raises(ValueError, match="variant must be 1, 2 or 3"):
            regressor(bad, 0, h)


# -- the control law on a plant that is exactly the model ------------------------------------
def true_theta(variant, rng):
    theta = 0.02 * rng.normal(size=SIZES[variant])
    theta[0], theta[1] = 0.004, 0.97
    if variant != 1:
        theta[-1] = 0.05
    return theta


def synthetic_run(variant, theta, steps=80, d1=0.0, d2=0.0, known=True, i=0):
    """Close the loop on ``y'_i(k+1) = theta^T phi_i(k)`` (phi written out by hand), the other
    joints moving on prescribed sinusoids. Returns per sample (y'(k+1), y'_d(k+1), diagnostics)."""
    ctrl = mrac(i, variant=variant, d1=d1, d2=d2, learning_amplitude=0.0)
    q = [np.array([0.3, 0.6, 0.5])] * 3          # k, k-1, k-2 (the controller assumes rest before k = 0)
    v = [np.zeros(3)] * 2
    u_prev, out = 0.0, []
    for k in range(steps):
        yr, vr_next = 0.2 * math.sin(0.08 * k), 0.2 * 0.08 / T * math.cos(0.08 * (k + 1))
        obs = obs_at(k, q[-1], v[-1], [u_prev] * 3, yr, vr_next, i)
        if k == 0:
            ctrl.reset(obs)
            if known:
                ctrl.set_estimate(variant, theta)
        res = ctrl.step(obs)
        u = res.effort[0]
        others = [j for j in range(3) if j != i]
        if variant == 1:
            c = theta[2:].reshape(3, 3)
            coupling = sum(c[j] @ [q[-1][j], q[-2][j], q[-3][j]] for j in range(3))
        elif variant == 2:
            coupling = theta[2]
        else:
            c = theta[2:6].reshape(2, 2)
            coupling = sum(c[n] @ [v[-1][j], v[-2][j]] for n, j in enumerate(others)) + theta[6]
        y_next = theta[1] * v[-1][i] + theta[0] * u + coupling
        out.append((y_next, res.diagnostics["desired_velocity"], res.diagnostics))
        qn, vn = q[-1].copy(), v[-1].copy()
        vn[i], qn[i] = y_next, q[-1][i] + T * y_next
        for n, j in enumerate(others):                 # prescribed motion of the other joints
            vn[j] = 0.3 * math.cos(0.11 * (k + 1) + n)
            qn[j] = q[-1][j] + T * vn[j]
        q, v, u_prev = q[1:] + [qn], v[1:] + [vn], u
    return out


@pytest.mark.parametrize("variant", [1, 2, 3])
def test_known_parameters_give_deadbeat_velocity_tracking(variant, rng):
    theta = true_theta(variant, rng)
    for y_next, yd_next, diag in synthetic_run(variant, theta):
        assert y_next == pytest.approx(yd_next, abs=1e-9)
        assert abs(diag["prediction_error"]) < 1e-9
        assert diag["variant"] == variant and not diag["held"]


@pytest.mark.parametrize("variant", [1, 2, 3])
def test_d_polynomial_sets_the_velocity_error_dynamics(variant, rng):
    d1, d2 = -0.5, 0.06                              # D = (1 - 0.2 d^-1)(1 - 0.3 d^-1)
    run = synthetic_run(variant, true_theta(variant, rng), d1=d1, d2=d2)
    e = np.array([0.0, 0.0] + [y - yd for y, yd, _ in run])   # the arm is at rest on target before k = 0
    np.testing.assert_allclose(e[2:] + d1 * e[1:-1] + d2 * e[:-2], 0.0, atol=1e-9)


@pytest.mark.parametrize("variant", [1, 2, 3])
def test_unknown_parameters_are_learnt_until_tracking_is_deadbeat(variant, rng):
    run = synthetic_run(variant, true_theta(variant, rng), steps=200, known=False)
    err = np.array([abs(y - yd) for y, yd, _ in run])
    assert err[0] > 1.0                              # it does start ignorant ...
    assert err[-50:].max() < 1e-5                    # ... and the a-priori form (3.17) converges asymptotically


# -- b0 ----------------------------------------------------------------------------------------
def test_b0_floor_keeps_the_sign():
    assert floor_b0(1e-9, 1e-3) == 1e-3
    assert floor_b0(-1e-9, 1e-3) == -1e-3
    assert floor_b0(0.0, 1e-3) == 1e-3
    assert floor_b0(-0.5, 1e-3) == -0.5 and floor_b0(0.5, 1e-3) == 0.5


def test_the_law_divides_by_the_floored_b0_with_its_sign():
    obs = obs_at(0, [0, 0, 0], [0, 0, 0], [0, 0, 0], 0.0, 1.0, 0)
    for b0, expected in [(-1e-9, -1.0 / 1e-3), (1e-9, 1.0 / 1e-3), (-0.01, -100.0)]:
        c = mrac(variant=2, b0_min=1e-3, b0_positive=False, a1_initial=0.0, learning_amplitude=0.0)
        c.reset(obs)
        c.set_estimate(2, [b0, 0.0, 0.0])
        assert c.step(obs).effort[0] == pytest.approx(expected)


def test_b0_estimate_is_projected_onto_its_known_sign():
    c = mrac(variant=2, b0_min=1e-3, estimator_input="applied")
    obs0 = obs_at(0, [0, 0, 0], [0, 0, 0], [0, 0, 0], 0.0, 0.0, 0)
    c.reset(obs0)
    c.step(obs0)
    # The velocity fell while a large positive torque was applied: the data say b0 < 0.
    obs1 = obs_at(1, [0, 0, 0], [-5.0, 0, 0], [1e4, 0, 0], 0.0, 0.0, 0)
    c.step(obs1)
    assert c.estimate(2)[0] == pytest.approx(1e-3)
    free = mrac(variant=2, b0_min=1e-3, b0_positive=False, estimator_input="applied")
    free.reset(obs0)
    free.step(obs0)
    free.step(obs1)
    assert free.estimate(2)[0] < 0


def test_the_start_up_dither_is_a_prbs_of_the_set_amplitude_for_the_set_time():
    # Applied input (zero here): the two estimators see the same data, only the command differs.
    plain = mrac(learning_amplitude=0.0, estimator_input="applied")
    dithered = mrac(dither=True, learning_amplitude=2.0, learning_time=0.1, estimator_input="applied")
    diffs = []
    for k in range(15):
        obs = obs_at(k, [0.1, 0, 0], [0.0, 0, 0], [0, 0, 0], 0.1, 0.0, 0)
        if k == 0:
            plain.reset(obs)
            dithered.reset(obs)
        plain.set_estimate(2, dithered.estimate(2))     # same estimate: only the dither differs
        diffs.append(dithered.step(obs).effort[0] - plain.step(obs).effort[0])
    np.testing.assert_allclose(np.abs(diffs[:10]), 2.0)
    assert 0 < sum(d > 0 for d in diffs[:10]) < 10
    np.testing.assert_allclose(diffs[10:], 0.0, atol=1e-9)


def test_the_dither_is_off_unless_declared_on():
    # The text's only aid is the 0.2 s learning signal of the reference (OCR line 3145): no dither.
    assert MracConfig().dither is False
    assert node_parameters(default_params_file("mrac"), "joint_1_controller")["dither"] is False
    default, zero = mrac(), mrac(learning_amplitude=0.0)
    for k in range(12):
        obs = obs_at(k, [0.1, 0, 0], [0.0, 0, 0], [0, 0, 0], 0.1, 0.0, 0)
        if k == 0:
            default.reset(obs)
            zero.reset(obs)
        assert default.step(obs).effort[0] == zero.step(obs).effort[0]


# -- faults ------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", [1, 2, 3])
def test_non_finite_inputs_never_give_a_non_finite_output(variant):
    sim = ArmSimulation(load_scenario("step"))
    ctrls = [mrac(j, variant=variant) for j in range(3)]
    obs = sim.observe()
    for c in ctrls:
        c.reset(obs)
    bad = {5: dict(position=np.array([np.nan, 0.6, 0.6])), 6: dict(velocity=np.full(3, np.inf)),
           7: dict(effort=np.full(3, np.nan)),
           8: dict(reference_next=ReferencePoint(np.full(3, np.nan), np.full(3, np.nan), np.zeros(3)))}
    held = []
    for k in range(40):
        obs = sim.observe()
        if k in bad:
            obs = dataclasses.replace(obs, **bad[k])
        outs = [c.step(obs) for c in ctrls]
        for out in outs:
            assert np.all(np.isfinite(out.effort))
            assert all(math.isfinite(x) for x in out.diagnostics.values())
        held.append(any(o.diagnostics["held"] for o in outs))
        sim.advance(np.concatenate([o.effort for o in outs]))
    assert any(held[5:9]) and not any(held[:5]) and not any(held[15:])
    assert sim.state.status == "running"
    assert all(np.all(np.isfinite(c.estimators[variant].theta)) for c in ctrls)


# -- switching ---------------------------------------------------------------------------------
def stepped(ctrl, n, switch_at=None, to=None):
    sim = ArmSimulation(load_scenario("step"))
    obs = sim.observe()
    ctrl.reset(obs)
    others = [mrac(j) for j in (1, 2)]
    for c in others:
        c.reset(obs)
    diags = []
    for k in range(n):
        if k == switch_at:
            ctrl.set_variant(to)
        obs = sim.observe()
        outs = [ctrl.step(obs)] + [c.step(obs) for c in others]
        diags.append(outs[0].diagnostics)
        sim.advance(np.concatenate([o.effort for o in outs]))
    return diags


def test_a_switch_takes_effect_at_the_next_step_and_is_reported():
    d = stepped(mrac(variant=2), 10, switch_at=4, to=1)
    assert [x["variant"] for x in d] == [2] * 4 + [1] * 6
    assert [x["switched"] for x in d] == [False] * 4 + [True] + [False] * 5
    c = mrac(variant=2)
    d = stepped(c, 6, switch_at=3, to=2)                # to the variant in use: nothing happens
    assert not any(x["switched"] for x in d)
    c.reconfigure(dataclasses.replace(c.config, variant=3))
    assert c.variant == 2                               # a new parameter value also waits for the step
    assert c.step(ArmSimulation(load_scenario("step")).observe()).diagnostics["variant"] == 3


def test_inherit_copies_b0_a1_and_the_constant_into_a_fresh_estimator():
    c = mrac(variant=2, switch_mode="inherit")
    stepped(c, 20)
    old = c.estimate(2)
    c.set_variant(3)
    c._apply_switch()
    new = c.estimate(3)
    np.testing.assert_array_equal(new[[0, 1, 6]], old)
    np.testing.assert_array_equal(new[2:6], 0.0)
    np.testing.assert_array_equal(c.estimators[3].gain, c.config.initial_gain * np.eye(7))
    c.set_variant(1)                                     # model 1 has no constant: only b0 and a1
    c._apply_switch()
    np.testing.assert_array_equal(c.estimate(1)[:2], new[:2])
    np.testing.assert_array_equal(c.estimate(1)[2:], 0.0)


def test_scratch_starts_afresh_and_parallel_keeps_every_estimator_learning():
    c = mrac(variant=2, switch_mode="scratch")
    stepped(c, 20)
    c.set_variant(1)
    c._apply_switch()
    np.testing.assert_array_equal(c.estimators[1].theta, c._new_estimator(1).theta)
    for mode, learning in (("parallel", {1, 2, 3}), ("inherit", {2}), ("scratch", {2})):
        c = mrac(variant=2, switch_mode=mode)
        stepped(c, 10)
        changed = {v for v, e in c.estimators.items() if not np.array_equal(e.theta, c._new_estimator(v).theta)}
        assert changed == learning, mode


# -- configuration -----------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [0, 4, -1, True, "2", 2.0, None])
def test_an_invalid_variant_raises_value_error(bad):
    with pytest.raises(ValueError, match="variant must be the integer 1, 2 or 3"):
        mrac().set_variant(bad)
    c = mrac()
    c.set_variant(np.int64(3))                         # a numpy integer is an integer
    assert c._pending == 3


def test_invalid_configs_say_how_to_fix_them():
    with pytest.raises(ValueError, match="variant = 4 is above its maximum 3"):
        build_config(MracConfig, {"variant": 4})
    with pytest.raises(ValueError, match="variant must be the integer 1, 2 or 3"):
        Mrac(MracConfig(variant=0), (0,), 3, T)
    with pytest.raises(ValueError, match="switch_mode must be one of scratch, inherit, parallel"):
        build_config(MracConfig, {"switch_mode": "blend"})
    with pytest.raises(ValueError, match="not stable; choose"):
        build_config(MracConfig, {"d1": -1.5, "d2": 0.4})


def test_aliases_differ_only_in_the_default_variant():
    base = {s.name: s.default for s in schema(MracConfig)}
    for v in (1, 2, 3):
        cls = controller_type(f"mrac{v}")
        assert issubclass(cls, Mrac)
        assert {s.name: s.default for s in schema(cls.config_type)} == dict(base, variant=v)
        assert [c.variant if hasattr(c, "variant") else c.config.variant
                for c in build_controllers(f"mrac{v}", JOINTS, T)] == [v] * 3


def test_parameter_file_restates_the_defaults_for_every_joint_node_but_the_variant():
    defaults = {s.name: s.default for s in schema(MracConfig) if s.name != "variant"}
    for i, joint in enumerate(JOINTS):
        # effort_limit is per joint: the URDF's limits, the drive rating the commanded input is limited to.
        values = node_parameters(default_params_file("mrac"), f"{joint}_controller")
        assert values.pop("effort_limit") == DEFAULT_EFFORT_LIMITS[i]
        assert values == {k: v for k, v in defaults.items() if k != "effort_limit"}
    for v in (1, 2, 3):  # the aliases read the same file and keep their own starting variant
        assert controller_type(f"mrac{v}").params_file_name() == "mrac"


def test_diagnostics_carry_what_the_supervisor_needs():
    d = stepped(mrac(variant=1), 5)[-1]
    assert {"variant", "a1", "b0", "prediction_error", "command", "s", "held", "switched"} <= set(d)
    assert all(math.isfinite(x) for x in d.values())


def test_s_is_rule_4s_unexplained_motion():
    c = mrac(variant=2)
    obs = obs_at(0, [0.1, 0, 0], [0.4, 0, 0], [0, 0, 0], 0.3, 2.0, 0)
    c.reset(obs)
    d = c.step(obs).diagnostics
    assert d["desired_velocity"] == pytest.approx(2.0 + c.config.position_gain * (0.3 - 0.1))
    assert d["s"] == pytest.approx(d["desired_velocity"] - d["a1"] * 0.4 - d["b0"] * d["command"])


@pytest.mark.parametrize("name", ["mrac1", "mrac2", "mrac3"])
def test_closed_loop_on_the_step_scenario(name):
    sc = load_scenario("step")
    log = run_closed_loop(sc, build_controllers(name, JOINTS, T, overrides={"estimator_input": "applied"}))
    m = tracking_metrics(log.t, log.position, log.ref_position)
    assert log.status == "finished"
    assert m["rms_ee_error"] < 1e-3 and m["max_ee_error"] < 3e-3   # computed torque: 4.9 / 14 mm
    # The default (commanded input) is fed the unsaturated command on the step's saturated samples:
    # larger errors (measured 2.8-4.2 mm max), still well below computed torque's.
    log = run_closed_loop(sc, build_controllers(name, JOINTS, T))
    m = tracking_metrics(log.t, log.position, log.ref_position)
    assert log.status == "finished" and log.saturations.sum() > 0
    assert m["rms_ee_error"] < 1e-3 and m["max_ee_error"] < 5e-3


def test_the_commanded_input_is_what_the_controller_sent_whatever_the_plant_applied():
    """estimator_input: commanded ignores Observation.effort (a power failure, a saturation);
    applied learns from it."""
    runs = {}
    for mode in ("commanded", "applied"):
        for told in ("sent", "zero"):
            c = mrac(variant=2, estimator_input=mode)
            obs = obs_at(0, [0, 0, 0], [0, 0, 0], [0, 0, 0], 0.1, 0.5, 0)
            c.reset(obs)
            u = c.step(obs).effort[0]
            effort = [u, 0, 0] if told == "sent" else [0, 0, 0]     # "zero": a power failure
            c.step(obs_at(1, [0.001, 0, 0], [0.05, 0, 0], effort, 0.1, 0.5, 0))
            runs[mode, told] = c.estimate(2)
    np.testing.assert_array_equal(runs["commanded", "sent"], runs["commanded", "zero"])
    np.testing.assert_array_equal(runs["commanded", "sent"], runs["applied", "sent"])
    assert not np.array_equal(runs["applied", "sent"], runs["applied", "zero"])
    with pytest.raises(ValueError, match="estimator_input"):
        mrac(estimator_input="measured")


# -- the history ------------------------------------------------------------------------------
def test_history_keeps_three_positions_and_two_velocities_as_floats():
    h = History(3)
    np.testing.assert_array_equal(h.position, np.zeros((3, 3)))      # zero before the first sample
    h.push(np.array([1.0, 2.0, 3.0]), [4, 5, 6])                      # a list of ints is converted
    np.testing.assert_array_equal(h.position, [[1, 2, 3]] * 3)       # the arm at rest before k = 0
    np.testing.assert_array_equal(h.velocity, [[4, 5, 6]] * 2)
    h.push(np.array([7.0, 8.0, 9.0], dtype=np.float32), 0.5)         # a scalar is broadcast
    np.testing.assert_array_equal(h.position, [[7, 8, 9], [1, 2, 3], [1, 2, 3]])
    np.testing.assert_array_equal(h.velocity, [[0.5] * 3, [4, 5, 6]])
    assert all(type(x) is float for x in h.flat)
    h.position[0, 0] = 99.0                                          # the arrays are copies
    assert h.position[0, 0] == 7.0
    with pytest.raises(ValueError):
        h.push(np.zeros(2), np.zeros(3))


def test_history_counts_the_clean_samples():
    h = History(3, bound=1e20)
    clean = []
    for q in ([0.1] * 3, [0.2] * 3, [np.nan, 0, 0], [0.3] * 3, [1e30, 0, 0], [0.4] * 3, [0.5] * 3):
        h.push(np.array(q), np.zeros(3))
        clean.append(h.clean)
    assert clean == [3, 4, 0, 1, 0, 1, 2]
    h = History(3)                                                   # no bound: not tracked
    h.push(np.zeros(3), np.zeros(3))
    assert h.clean == 0


# -- the optimised step against the controller as first written ------------------------------
class PrintedMrac:
    """Mrac.step as first implemented - every model's regressor formed at every sample from a
    shifted array history, (3.16)-(3.18) as printed, numpy scalars: the oracle that the
    optimised controller must match bit for bit."""

    def __init__(self, config, i):
        self.c, self.i, self.variant, self.pending = config, i, config.variant, None
        self.scale = {v: np.r_[config.b0_initial, np.ones(SIZES[v] - 1)] for v in SIZES}
        self.models = {v: subsystem_model(v, i) for v in SIZES}
        self.est = {v: self.fresh(v) for v in SIZES}
        self.q, self.v, self.empty = np.zeros((3, 3)), np.zeros((2, 3)), True
        self.phi_prev, self.desired, self.last, self.prbs = None, np.zeros(2), 0.0, 1 + i * 37

    def fresh(self, v):
        c, n = self.c, SIZES[v]
        theta = np.zeros(n)
        theta[0], theta[1] = c.b0_initial, c.a1_initial
        return [theta / self.scale[v], c.initial_gain * np.eye(n), c.trace_ratio * n * c.initial_gain]

    def regressor(self, v):
        i, q, w = self.i, self.q, self.v
        if v == 1:
            return np.concatenate(([0.0, w[0, i]], q.T.ravel()))
        if v == 2:
            return np.array([0.0, w[0, i], 1.0])
        others = [j for j in range(3) if j != i]
        return np.concatenate(([0.0, w[0, i]], w[:, others].T.ravel(), [1.0]))

    def update(self, est, phi, y):
        theta, gain, trace_max = est
        lam = self.c.forgetting
        if not (np.all(np.isfinite(phi)) and np.isfinite(y)):
            return 0.0
        with np.errstate(over="ignore", invalid="ignore"):
            eps = y - float(theta @ phi)
            f = gain @ phi
            q = float(phi @ f)
            theta = theta + f * (eps / (1.0 + q))
            gain = (gain - np.outer(f, f) / (lam + q)) / lam
            gain = 0.5 * (gain + gain.T)
            trace = float(np.trace(gain))
            if trace > trace_max:
                gain *= trace_max / trace
        if not (np.isfinite(eps) and np.all(np.isfinite(theta)) and np.all(np.isfinite(gain))):
            return 0.0
        est[0], est[1] = theta, gain
        return eps

    def step(self, obs):
        c, i = self.c, self.i
        switched = False
        if self.pending is not None and self.pending != self.variant:
            new = self.pending
            if c.switch_mode == "scratch":
                self.est[new] = self.fresh(new)
            elif c.switch_mode == "inherit":
                old, est = self.models[self.variant], self.fresh(new)
                pairs = [(0, 0), (1, 1)] + ([(old.constant, self.models[new].constant)]
                                            if old.constant is not None and new != 1 else [])
                for a, b in pairs:
                    est[0][b] = self.est[self.variant][0][a]
                self.est[new] = est
            self.variant, switched = new, True
        self.pending = None
        if self.empty:
            self.q[:], self.v[:], self.empty = obs.position, obs.velocity, False
        else:
            self.q, self.v = np.roll(self.q, 1, axis=0), np.roll(self.v, 1, axis=0)
            self.q[0], self.v[0] = obs.position, obs.velocity
        eps = 0.0
        if self.phi_prev is not None:
            for v in (SIZES if c.switch_mode == "parallel" else (self.variant,)):
                phi = self.phi_prev[v]
                phi[0] = obs.effort[i]
                e = self.update(self.est[v], phi * self.scale[v], obs.velocity[i])
                if c.b0_positive and self.est[v][0][0] * c.b0_initial < c.b0_min:
                    self.est[v][0][0] = c.b0_min / c.b0_initial
                eps = e if v == self.variant else eps
        self.phi_prev = {v: self.regressor(v) for v in SIZES}
        yd = float(obs.reference_next.velocity[i]) + c.position_gain * (
            float(obs.reference.position[i]) - float(obs.position[i]))
        theta, phi = self.est[self.variant][0] * self.scale[self.variant], self.phi_prev[self.variant]
        with np.errstate(all="ignore"):
            target = yd + c.d1 * (self.desired[0] - self.v[0, i]) + c.d2 * (self.desired[1] - self.v[1, i])
            u = (target - float(theta[1:] @ phi[1:])) / floor_b0(float(theta[0]), c.b0_min)
        if c.dither and obs.t < c.learning_time:
            self.prbs = ((self.prbs << 1) | (((self.prbs >> 6) ^ (self.prbs >> 5)) & 1)) & 0x7F
            u += c.learning_amplitude * (1.0 if self.prbs & 1 else -1.0)
        held = not math.isfinite(u)
        u = self.last if held else u
        self.last = u
        if math.isfinite(yd):
            self.desired = np.array([yd, self.desired[0]])
        s = yd - float(theta[1]) * float(obs.velocity[i]) - float(theta[0]) * u
        return u, {"variant": self.variant, "a1": float(theta[1]), "b0": float(theta[0]),
                   "prediction_error": eps, "command": u, "s": s if math.isfinite(s) else 0.0,
                   "desired_velocity": yd if math.isfinite(yd) else 0.0, "held": held, "switched": switched}


@pytest.mark.parametrize("mode", ["inherit", "scratch", "parallel"])
def test_the_step_is_bit_identical_to_the_controller_as_first_written(mode):
    sim = ArmSimulation(load_scenario("composite"))
    # The reference implementation learns from the applied effort (estimator_input: applied).
    config = dataclasses.replace(MracConfig(), switch_mode=mode, d1=-0.3, d2=0.05, estimator_input="applied")
    fast, slow = [Mrac(config, (j,), 3, T) for j in range(3)], [PrintedMrac(config, j) for j in range(3)]
    obs = sim.observe()
    for c in fast:
        c.reset(obs)
    bad = {50: dict(velocity=np.array([np.inf, 0.1, 0.1])), 51: dict(position=np.array([0.1, np.nan, 0.5])),
           90: dict(velocity=np.array([1e200, 0.0, 0.0])), 91: dict(effort=np.array([1e300, 1.0, 1.0]))}
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # neither warns on overflow (the original did not)
        for k in range(sim.steps):
            if k % 7 == 3:                   # a switch every 7 samples, to every model in turn
                for j, (a, b) in enumerate(zip(fast, slow)):
                    a.set_variant(1 + (k + j) % 3)
                    b.pending = 1 + (k + j) % 3
            obs = sim.observe()
            if k in bad:
                obs = dataclasses.replace(obs, **bad[k])
            outs = [c.step(obs) for c in fast]
            for out, ref in zip(outs, slow):
                u, diag = ref.step(obs)
                assert out.effort.tobytes() == np.array([u]).tobytes(), k
                assert dict(out.diagnostics) == diag, k
            sim.advance(np.concatenate([o.effort for o in outs]))
            if sim.done:
                break
    assert k > 300 and sim.state.status != "diverged"
