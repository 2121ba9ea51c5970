"""Chapter 5 additions to vsc (issue 24): the gain on the lines from (5.10) (nn_controllers.vsc_bound) against
closed forms, the oracle switching term, and the parameters of the readings the study varies."""
from __future__ import annotations

import numpy as np
import pytest

from nn_controllers.vsc_bound import disturbance_bound, line_gain, scenario_bound
from stanford_arm_sim.arm import Payload, StanfordArm
from stanford_arm_sim.scenario import load_scenario


def _reference(name="vsc_tracking", period=0.01):
    return load_scenario(name).reference(period)


def test_an_exact_model_without_load_leaves_no_disturbance():
    assert np.allclose(disturbance_bound(_reference(), 0.0), 0.0, atol=1e-9)


def test_an_inertia_error_alone_gives_its_closed_form():
    # u = (1+e) H a + n on the bare arm: y'' = (1+e) a, so v = -e a and g = (1+e) (H^-1)_ii H_ii.
    e, ref, arm = 0.1, _reference(), StanfordArm()
    want = np.zeros(3)
    for q, a in zip(ref.position, ref.acceleration):
        h = arm.mass_matrix(q)
        want = np.maximum(want, e * np.abs(a) / ((1 + e) * np.diag(np.linalg.inv(h)) * np.diag(h)))
    assert np.allclose(disturbance_bound(ref, e), want, rtol=1e-9)


def test_the_load_at_rest_is_its_weight_on_the_boom_and_the_prismatic_joint():
    scen = load_scenario("vsc_regulation_load")
    bound = scenario_bound(scen, 0.01, 0.1)
    assert bound[0] < 0.5 < bound[2] < bound[1]          # no gravity on the vertical axis of joint 1
    # a heavier load asks for a larger gain on the joints gravity loads
    ref = scen.reference(0.01)
    heavier = disturbance_bound(ref, 0.1, [Payload.cube(10.8, 0.1)])
    assert heavier[1] > bound[1] and heavier[2] > bound[2]


@pytest.mark.parametrize("bound, want", [(0.0, 1.0), (5.7049, 5.8), (5.8, 5.9), (30.0, 20.0), (0.95, 1.0)])
def test_the_line_gain_is_the_least_grid_value_strictly_above_the_bound(bound, want):
    assert line_gain(bound, 1.0, 20.0) == want


def test_the_oracle_switching_term_is_the_residual_plus_the_law_and_is_hard_limited():
    """gain_source oracle: w = r + p sgn(s) from NN_p's own inputs (Sec. 5.5.2's inverse of w -> s'), within
    [-p_max, p_max]; a run with it on the grasped load keeps every output finite and within the limit."""
    import math

    from arm_runtime.engine import build_controllers, run_closed_loop
    from stanford_arm_sim.dh import ARM_JOINTS

    over = {"gain_source": "oracle", "adaptive": True, "c": 0.6, "p_line": 6.0}
    ctrls = build_controllers("vsc", ARM_JOINTS, 0.01, overrides=over)
    seen = []
    for c in ctrls:
        law = c.switching_term

        def spy(s, e1, e2, w_law, c=c, law=law):
            _, r, _ = c.features(s)
            w = law(s, e1, e2, w_law)
            seen.append((r + w_law, w))
            return w

        c.switching_term = spy
    log = run_closed_loop(load_scenario("vsc_regulation_load"), ctrls)
    assert log.status == "finished"
    assert seen and all(math.isfinite(w) and abs(w) <= 20.0 for _, w in seen)
    assert all(w == min(20.0, max(-20.0, want)) for want, w in seen)
    assert any(abs(want) > 20.0 for want, _ in seen)          # the limiter acted at least once


def _reach_gains(over):
    from arm_runtime.engine import build_controllers
    from nn_controllers.vsc import REACH
    from stanford_arm_sim.dh import ARM_JOINTS

    ctrls = build_controllers("vsc", ARM_JOINTS, 0.01, overrides=over)
    scen = load_scenario("vsc_regulation")
    from arm_runtime.engine import run_closed_loop

    seen = {i: [] for i in range(3)}
    for i, c in enumerate(ctrls):
        step = c.step

        def spy(obs, c=c, step=step, i=i):
            out = step(obs)
            seen[i].append((out.diagnostics.phase, out.diagnostics.p, out.diagnostics.slope))
            return out

        c.step = spy
    run_closed_loop(scen, ctrls, steps=60)
    return seen, REACH


def test_reach_gain_decrease_falls_from_p_max_towards_p_line_while_reaching():
    """The text's "progressively decreasing" gain while reaching (reach_gain decrease) against p_max held."""
    over = {"adaptive": True, "c": 0.6, "p_line": 2.0, "reach_gain": "decrease"}
    seen, reach = _reach_gains(over)
    held, _ = _reach_gains({**over, "reach_gain": "hold"})
    for i in range(3):
        gains = [p for phase, p, _ in seen[i] if phase == reach]
        assert gains[0] == 20.0 and all(2.0 <= p <= 20.0 for p in gains)
        assert all(b <= a + 1e-12 for a, b in zip(gains, gains[1:]))
        assert all(p == 20.0 for phase, p, _ in held[i] if phase == reach)
    assert any(p < 20.0 for i in range(3) for phase, p, _ in seen[i] if phase == reach)


def test_lam_per_slope_sets_the_first_slope_of_the_integral_schedule():
    over = {"adaptive": True, "surface": "integral", "lam": 0.3}
    half, _ = _reach_gains(over)
    one, _ = _reach_gains({**over, "lam_per_slope": 1.0})
    assert half[0][0][2] == 0.6 and one[0][0][2] == 0.3
