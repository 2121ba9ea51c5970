"""Sliding-mode control of Chapter 5 (nn_controllers/vsc.py, nn_controllers/sliding.py)."""
from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
import pytest

from arm_interfaces.signals import Observation, ReferencePoint
from nn_controllers import sliding
from arm_runtime.engine import build_controllers, run_closed_loop
from nn_controllers.params import build_config
from nn_controllers.vsc import Vsc, VscConfig
from stanford_arm_sim.scenario import load_scenario

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")


def _obs(k, t, q, v, qd, vd, ad):
    a = lambda x: np.array(x, dtype=float)  # noqa: E731
    ref = ReferencePoint(a(qd), a(vd), a(ad))
    return Observation(k=k, t=t, position=a(q), velocity=a(v), effort=np.zeros(3), reference=ref,
                       reference_next=ref, power=True, load=False)


class KnownPlantVsc(Vsc):
    """The real law, with a^p and b^p of a constructed one-joint plant instead of the arm's."""

    def __init__(self, config, period, a_fn, b):
        super().__init__(config, (0,), 3, period)
        self.a_fn, self.b_const = a_fn, b

    def model_terms(self, obs):
        return self.a_fn(obs.position[0], obs.velocity[0]), self.b_const


def constructed_run(config, disturbance, steps=300, period=1e-3, y0=(0.5, 0.0)):
    """Joint 1 of ``y'' = a(y, y') + b u + v`` (v = ``disturbance``), regulated to 0 by the law with
    the exact a and b; returns s(k) as the law computed it. Each sample is integrated exactly
    enough by 20 Euler substeps (the law holds u over the period)."""
    a_fn = lambda y, yd: -2.0 * yd - 3.0 * math.sin(y)  # noqa: E731
    b = 0.5
    ctrl = KnownPlantVsc(config, period, a_fn, b)
    y, yd = y0
    zero = (0.0, 0.0, 0.0)
    ctrl.reset(_obs(0, 0.0, (y, 0, 0), (yd, 0, 0), zero, zero, zero))
    s = []
    for k in range(steps):
        out = ctrl.step(_obs(k, k * period, (y, 0, 0), (yd, 0, 0), zero, zero, zero))
        s.append(out.diagnostics["s"])
        u = out.effort[0]
        h = period / 20
        for _ in range(20):
            acc = a_fn(y, yd) + b * u + disturbance
            y, yd = y + h * yd, yd + h * acc
    return np.array(s)


# -- signs and the law ----------------------------------------------------------------------
def test_error_is_reference_minus_plant_and_a_lagging_joint_is_pushed_forward():
    cfg = VscConfig(p=5.0, c=2.0, inertia_error=0.0)
    ctrl = Vsc(cfg, (1,), 3, T)
    q = (0.1, 0.5, 0.5)
    ahead = _obs(0, 0.0, q, (0, 0, 0), (0.1, 0.7, 0.5), (0, 0, 0), (0, 0, 0))
    ctrl.reset(ahead)
    out = ctrl.step(ahead)
    assert out.diagnostics["e1"] == pytest.approx(0.2) and out.diagnostics["s"] == pytest.approx(0.4)
    a, b = ctrl.model_terms(ahead)
    # (5.7): u = [y''_d - a + c e2 + p sgn(s)] / b, with e2 = 0 here.
    assert out.effort[0] == pytest.approx((0.0 - a + 5.0) / b)
    hold = Vsc(cfg, (1,), 3, T)
    hold.reset(ahead)
    on_target = _obs(0, 0.0, q, (0, 0, 0), q, (0, 0, 0), (0, 0, 0))
    assert out.effort[0] > hold.step(on_target).effort[0]     # sgn(0) = 0: gravity only


def test_model_terms_are_the_inertia_row_of_the_arm():
    cfg = VscConfig(inertia_error=0.0)
    ctrl = Vsc(cfg, (2,), 3, T)
    obs = _obs(0, 0.0, (0.2, 0.9, 0.6), (0.3, -0.2, 0.1), (0, 0, 0), (0, 0, 0), (1.0, -2.0, 0.5))
    a, b = ctrl.model_terms(obs)
    H = ctrl.model.mass_matrix(obs.position)
    n = ctrl.model.nonlinear_effects(obs.position, obs.velocity)
    # With the other joints at their reference accelerations, y''_3 = a + b tau_3 is the arm's row 3.
    tau3 = 7.0
    y3 = (tau3 - n[2] - H[2, 0] * 1.0 - H[2, 1] * -2.0) / H[2, 2]
    assert a + b * tau3 == pytest.approx(y3)
    err = Vsc(dataclasses.replace(cfg, inertia_error=0.1), (2,), 3, T)
    assert err.model_terms(obs)[1] == pytest.approx(b / 1.1)


# -- Theorem 5.1: the reaching condition ---------------------------------------------------
@pytest.mark.parametrize("surface", ["line", "integral"])
def test_reaching_condition_holds_above_the_disturbance_bound_and_fails_below(surface):
    D = 4.0   # constant disturbance in y'': e2' gets -D, s' = -p sgn(s) - D
    base = VscConfig(surface=surface, c=3.0, lam=2.0)
    period = 1e-3
    # The joint starts at 0.5, the reference is 0: e1 = -0.5, s < 0, and the disturbance pushes s
    # further down (s' = p - D until the surface is reached): the adverse case.
    strong = constructed_run(dataclasses.replace(base, p=1.5 * D), D, steps=1200, period=period)
    # s s' < 0 wherever s is outside the sampled law's chattering band.
    band = (1.5 * D + D) * period * 2
    ds = np.diff(strong) / period
    outside = np.abs(strong[:-1]) > band
    assert outside[:5].all()                       # it starts well off the surface
    assert np.all(strong[:-1][outside] * ds[outside] < 0)
    k = sliding.reaching_sample(strong)
    assert k is not None and np.all(np.abs(strong[k:]) <= band)    # reached, and stays
    weak = constructed_run(dataclasses.replace(base, p=0.5 * D), D, steps=1200, period=period)
    ds = np.diff(weak) / period
    # Below the bound the disturbance wins where it pushes s away from zero: s s' > 0 there,
    # the surface is never reached and |s| grows.
    assert sliding.reaching_sample(weak) is None
    assert np.all(weak[:-1] * ds > 0)
    assert abs(weak[-1]) > abs(weak[0])


def test_reaching_time_matches_5_15_on_the_simplified_system():
    x1, x2, c, p = 0.8, -0.1, 2.0, 3.0
    tr = sliding.reaching_time(x1, x2, c, p)
    assert tr == pytest.approx((c * x1 + x2) / p)
    y1, y2 = sliding.simplified_flow(x1, x2, c, p, tr)
    assert c * y1 + y2 == pytest.approx(0.0, abs=1e-12)
    # On the line the distance to the origin decays as exp(-c t) (5.16).
    z1, z2 = sliding.simplified_flow(y1, y2, c, 0.0, 0.5)
    assert math.hypot(z1, z2) == pytest.approx(math.hypot(y1, y2) * math.exp(-c * 0.5))


def test_theorem_5_2_predicts_which_line_ends_first_where_its_margin_is_clear():
    """(5.17): the steeper line is faster iff ln(rho0/eps)/(c1 c2) > x10/p. The derivation assumes
    both lines are reached at the same distance, so check it where the two sides differ by 2x."""
    checked = 0
    for x10 in (0.1, 0.5, 2.0):
        for c1, c2 in ((0.5, 1.0), (1.0, 3.0), (2.0, 6.0)):
            for p in (0.5, 2.0, 20.0):
                lhs = math.log(x10 / 1e-3) / (c1 * c2)
                rhs = x10 / p
                if max(lhs, rhs) < 2 * min(lhs, rhs):
                    continue
                t1 = sliding.total_time_one_line(x10, 0.0, c1, p, 1e-3)
                t2 = sliding.total_time_one_line(x10, 0.0, c2, p, 1e-3)
                assert (t2 < t1) == sliding.theorem_5_2(x10, x10, c1, c2, p, 1e-3), (x10, c1, c2, p)
                checked += 1
    assert checked >= 15


# -- the schedule (5.18)-(5.20) ------------------------------------------------------------
@pytest.mark.parametrize("rho0", [0.1, 0.3, 1.0, 5.0, 20.0, 40.0])
@pytest.mark.parametrize("share", [0.5, 0.8, 0.9])
def test_schedule_meets_the_share_and_terminates(rho0, share):
    sch = sliding.choose_lines(rho0, 0.6, 0.1, 20.0, 1e-3, share, max_lines=50)
    assert 1 <= sch.k <= 50
    assert sch.share >= share
    assert sch.share == pytest.approx(sch.k * sch.dT / (sch.k * sch.dT + (sch.k - 1) * 0.1))
    assert sch.iterations <= 200
    # dT is the fixed point of Steps 1-4: dT = ln(rho0/eps) / sum c_i(dT).
    assert sch.dT * sum(sch.slopes) == pytest.approx(math.log(rho0 / 1e-3), rel=1e-6)
    assert all(b >= a for a, b in zip(sch.slopes, sch.slopes[1:])) and max(sch.slopes) <= 20.0
    # The next k has a share below e (or is beyond max_lines): k is the most lines that qualify.
    if sch.k < 50:
        more = [sliding.line_schedule(k, rho0, 0.6, 0.1, 20.0, 1e-3) for k in range(sch.k + 1, 51)]
        assert all(m.share < share for m in more)


def test_schedule_slopes_are_the_points_the_pushes_reach():
    sch = sliding.line_schedule(3, 1.0, 0.6, 0.1, 20.0, 1e-3)
    slopes, corners = sliding.slopes_for(3, sch.dT, 1.0, 0.6, 0.1, 20.0, 20.0)
    assert slopes == sch.slopes
    # corners: start, end of line 1, after push 1 (on line 2), end of line 2, after push 2, end.
    for i, (x1, x2) in zip((1, 2), (corners[2], corners[4])):
        assert -x2 / x1 == pytest.approx(slopes[i]) or slopes[i] == 20.0


def test_a_push_stops_on_the_steepest_line():
    x1, x2, d = sliding.push(0.01, -0.006, 0.6, 20.0, 0.1, 20.0)
    assert d < 0.1 and -x2 / x1 == pytest.approx(20.0, rel=1e-9) and x1 > 0


def test_bad_schedule_inputs_are_refused():
    with pytest.raises(ValueError):
        sliding.choose_lines(1.0, 0.6, 0.1, 20.0, 1e-3, 1.0)
    with pytest.raises(ValueError):
        sliding.line_schedule(0, 1.0, 0.6, 0.1, 20.0, 1e-3)


# -- the line planning's fast paths against their definitions, bit for bit ------------------------
def _bits(x):
    return tuple(struct.pack("<d", float(v)) for v in x) if isinstance(x, tuple) else struct.pack("<d", float(x))


def _push_definition(x1, x2, c, p_max, dt, c_max):
    """sliding.push as (5.14) and bisection define it: g through simplified_flow, 60 halvings."""
    sg = 1.0 if x1 > 0 else -1.0
    P = p_max * sg

    def g(t):
        y1, y2 = sliding.simplified_flow(x1, x2, c, P, t)
        return sg * (c_max * y1 + y2)

    if g(dt) >= 0.0 or c >= c_max:
        if c >= c_max:
            return x1, x2, 0.0
        y1, y2 = sliding.simplified_flow(x1, x2, c, P, dt)
        return y1, y2, dt
    lo, hi = 0.0, dt
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if g(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    y1, y2 = sliding.simplified_flow(x1, x2, c, P, hi)
    return y1, y2, hi


def _slopes_definition(k, dT, rho0, c1, dt, p_max, c_max):
    """The slopes of (5.19)-(5.20) (sliding.slopes_for without its corners), pushed by the definition."""
    x1 = rho0 / math.sqrt(1.0 + c1 * c1)
    x2 = -c1 * x1
    slopes, c = [c1], c1
    for _ in range(1, k):
        e = math.exp(-c * dT)
        x1, x2, _ = _push_definition(x1 * e, x2 * e, c, p_max, dt, c_max)
        c = sliding.next_slope(x1, x2, c, c_max)
        slopes.append(c)
    return tuple(slopes)


def _line_schedule_definition(k, rho0, c1, dt, p_max, epsilon, c_max):
    target = math.log(rho0 / epsilon)
    if target <= 0.0:
        return sliding.Schedule((c1,), 0.0, dt, rho0, epsilon, 0)
    lo, hi, it = 0.0, target / (k * c1), 0
    while hi - lo > 1e-9 * max(1.0, hi) and it < 200:
        mid = 0.5 * (lo + hi)
        if mid * sum(_slopes_definition(k, mid, rho0, c1, dt, p_max, c_max)) < target:
            lo = mid
        else:
            hi = mid
        it += 1
    return sliding.Schedule(_slopes_definition(k, hi, rho0, c1, dt, p_max, c_max), hi, dt, rho0, epsilon, it)


def _choose_lines_definition(rho0, c1, dt, p_max, epsilon, share, max_lines, c_max):
    """Every k's schedule found in full, the first that fails its share ending the search."""
    best = _line_schedule_definition(1, rho0, c1, dt, p_max, epsilon, c_max)
    for k in range(2, max_lines + 1):
        sch = _line_schedule_definition(k, rho0, c1, dt, p_max, epsilon, c_max)
        if sch.share < share:
            break
        best = sch
    return best


def _same_schedule(a, b):
    return (_bits(a.slopes), _bits(a.dT), a.dt, a.rho0, a.epsilon, a.iterations) == \
        (_bits(b.slopes), _bits(b.dT), b.dt, b.rho0, b.epsilon, b.iterations)


def test_push_equals_its_definition_bit_for_bit():
    rng = np.random.default_rng(25)
    bisected = 0
    for _ in range(3000):
        x1 = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-9, 1))
        x2 = float(-rng.uniform(-0.5, 3.0) * abs(x1) * 10.0 ** rng.uniform(-1, 2) * np.sign(x1))
        c = float(10.0 ** rng.uniform(-1, 1.5))
        c_max = float(rng.choice([20.0, 5.0, 50.0, c, c * (1 + 1e-12), np.nextafter(c, 0.0)]))
        p_max, dt = float(10.0 ** rng.uniform(-1, 2)), float(10.0 ** rng.uniform(-5, 0))
        want = _push_definition(x1, x2, c, p_max, dt, c_max)
        assert _bits(sliding.push(x1, x2, c, p_max, dt, c_max)) == _bits(want), (x1, x2, c, p_max, dt, c_max)
        bisected += want[2] not in (0.0, dt)
    assert bisected > 1000      # most cases reach the bisection, whose early end is the point


def test_slope_sum_equals_the_sum_of_slopes_for():
    for k, dT, rho0, c1, c_max in ((1, 0.3, 0.2, 0.6, 20.0), (2, 0.31, 0.25, 0.6, 20.0), (3, 0.17, 0.21, 0.6, 20.0),
                                   (6, 0.05, 3.0, 1.3, 20.0), (4, 0.2, 1.0, 0.6, 2.0), (3, 0.2, 1.0, 1, 20)):
        slopes, _ = sliding.slopes_for(k, dT, rho0, c1, 0.1, 20.0, c_max)
        assert slopes == _slopes_definition(k, dT, rho0, c1, 0.1, 20.0, c_max)
        x1 = rho0 / math.sqrt(1.0 + c1 * c1)
        assert _bits(sliding._slope_sum(k, dT, x1, -c1 * x1, c1, 0.1, 20.0, c_max)) == _bits(sum(slopes))


def test_line_planning_equals_its_definition_bit_for_bit():
    """choose_lines ends a failing k's search early (its bracket's share already fails): the same
    schedules as the full searches, also where the share is exactly at or just above a schedule's."""
    rng = np.random.default_rng(5)
    cases = [(0.24597313625256922, 0.6, 0.1, 20.0, 1e-3, 0.8, 50, 20.0),      # the composite task's joints
             (0.2093240957080915, 0.6, 0.1, 20.0, 1e-3, 0.8, 50, 20.0),
             (1.0, 0.6, 0.1, 20.0, 1e-3, 0.5, 50, 20.0), (5.0, 0.6, 0.1, 20.0, 1e-3, 0.9, 50, 20.0),
             (1.0, 0.6, 0.1, 20.0, 1e-3, 0.8, 50, 0.5), (1.0, 0.6, 0.0, 20.0, 1e-3, 0.8, 6, 20.0),
             (1e-4, 0.6, 0.1, 20.0, 1e-3, 0.8, 50, 20.0)]
    for _ in range(10):
        cases.append((float(10.0 ** rng.uniform(-2.5, 1.5)), float(10.0 ** rng.uniform(-1, 0.7)),
                      float(10.0 ** rng.uniform(-3, -0.5)), float(10.0 ** rng.uniform(0, 2)),
                      float(10.0 ** rng.uniform(-4, -2)), float(rng.uniform(0.3, 0.95)), 50, 20.0))
    at_boundary = 0
    for rho0, c1, dt, p_max, eps, share, max_lines, c_max in cases:
        want = _choose_lines_definition(rho0, c1, dt, p_max, eps, share, max_lines, c_max)
        assert _same_schedule(sliding.choose_lines(rho0, c1, dt, p_max, eps, share, max_lines, c_max), want)
        for k in (1, 2, 3):
            assert _same_schedule(sliding.line_schedule(k, rho0, c1, dt, p_max, eps, c_max),
                                  _line_schedule_definition(k, rho0, c1, dt, p_max, eps, c_max))
        # The share exactly at the next schedule's (it qualifies) and one float above it (it fails).
        nxt = _line_schedule_definition(want.k + 1, rho0, c1, dt, p_max, eps, c_max).share
        for e in (nxt, float(np.nextafter(nxt, 1.0))):
            if 0.0 < e < 1.0 and want.k < max_lines:
                at_boundary += 1
                assert _same_schedule(sliding.choose_lines(rho0, c1, dt, p_max, eps, e, max_lines, c_max),
                                      _choose_lines_definition(rho0, c1, dt, p_max, eps, e, max_lines, c_max))
    assert at_boundary > 15


def test_adaptive_law_plans_and_follows_its_lines_on_the_arm():
    sc = load_scenario("vsc_regulation")
    cs = build_controllers("vsc", JOINTS, T, overrides={"adaptive": True, "c": 0.6})
    log = run_closed_loop(sc, cs, steps=150)
    assert log.status == "running" or log.status == "finished"
    for c in cs:
        assert c.schedule is not None and c.schedule.share >= 0.8
        assert 0.0 <= c.reached_at < 0.1          # p_max reaches the shallow line at once
        assert c.line == c.lines == c.schedule.k  # every planned line was used within 1.5 s
        assert c.slope > 0.6


# -- chattering, safety ---------------------------------------------------------------------
def test_chattering_measures():
    assert sliding.sign_changes_per_second(np.array([1.0, -1.0, 1.0, 0.0, 1.0, -2.0]), 0.1) == pytest.approx(3 / 0.5)
    assert sliding.total_variation(np.array([0.0, 2.0, -1.0, np.nan, -1.0])) == pytest.approx(5.0)


def test_boundary_layer_reduces_the_measured_chattering():
    sc = load_scenario("vsc_regulation")
    out = {}
    for phi in (0.0, 0.2):
        cs = build_controllers("vsc", JOINTS, T, overrides={"p": 5.0, "c": 5.0, "boundary_layer": phi})
        log = run_closed_loop(sc, cs, steps=200)
        out[phi] = (sum(c.sign_changes for c in cs), sum(c.u_variation for c in cs),
                    sum(sliding.total_variation(log.command[:-1, i]) for i in range(3)))
    (n0, tv0, logged0), (n1, tv1, logged1) = out[0.0], out[0.2]
    assert tv0 == pytest.approx(logged0) and tv1 == pytest.approx(logged1)   # diagnostics = the log
    assert n1 < 0.5 * n0 and tv1 < 0.5 * tv0


def test_b_floor_is_held_with_its_sign_and_counted():
    cfg = VscConfig(b_min=0.5)
    ctrl = KnownPlantVsc(cfg, T, lambda y, yd: 0.0, 1e-6)
    zero = (0.0, 0.0, 0.0)
    o = _obs(0, 0.0, (0.1, 0, 0), zero, zero, zero, zero)
    ctrl.reset(o)
    out = ctrl.step(o)
    assert out.diagnostics["b"] == 0.5 and out.diagnostics["b_floor_hits"] == 1
    assert out.effort[0] == pytest.approx(-5.0 / 0.5)       # s = -0.1 c < 0: p sgn(s) / b_min
    ctrl.b_const = -3.0                                       # a wrong sign is floored, not obeyed
    assert ctrl.step(o).diagnostics["b"] == 0.5


def test_non_finite_model_terms_never_reach_the_plant():
    ctrl = KnownPlantVsc(VscConfig(), T, lambda y, yd: float("nan"), float("inf"))
    zero = (0.0, 0.0, 0.0)
    o = _obs(0, 0.0, (0.1, 0, 0), zero, zero, zero, zero)
    ctrl.reset(o)
    out = ctrl.step(o)
    assert np.all(np.isfinite(out.effort)) and out.diagnostics["nonfinite"] == 1
    last = out.effort[0]
    ctrl.a_fn = lambda y, yd: -1e308       # finite, but (y''_d - a) / b overflows
    ctrl.b_const = 1e-3
    out = ctrl.step(o)
    assert out.effort[0] == last and out.diagnostics["nonfinite"] == 2   # the last command, held


# -- parameters -----------------------------------------------------------------------------
@pytest.mark.parametrize("values, message", [
    ({"p": -1.0}, "below its minimum"), ({"c": 0.0}, "below its minimum"), ({"lam": 0.0}, "below its minimum"),
    ({"p_max": 0.0}, "below its minimum"), ({"surface": "plane"}, "must be one of"),
    ({"source": "oracle"}, "must be one of"), ({"adaptive": 1}, "true or false"),
    ({"adaptive": True, "p_line": 30.0}, "above p_max"), ({"p": math.nan}, "finite"),
])
def test_bad_parameters_are_refused_and_leave_the_law_untouched(values, message):
    ctrl = build_controllers("vsc", JOINTS, T)[0]
    before = ctrl.config
    with pytest.raises(ValueError, match=message):
        ctrl.reconfigure(build_config(VscConfig, values, base=ctrl.config))
    assert ctrl.config is before


def test_regulation_from_the_reachable_start_converges():
    cs = build_controllers("vsc", JOINTS, T, overrides={"p": 5.0, "c": 5.0})
    log = run_closed_loop(load_scenario("vsc_regulation"), cs)
    assert log.status == "finished"
    e = log.ref_position[-1] - log.position[-1]
    assert np.all(np.abs(e) < 0.01) and np.all(np.abs(log.ref_position[0] - log.position[0]) > 0.1)
