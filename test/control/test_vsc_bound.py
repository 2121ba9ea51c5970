"""The gain on the lines from (5.10) (nn_controllers.vsc_bound): the disturbance the law's model predicts on
the reference, against closed forms."""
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
