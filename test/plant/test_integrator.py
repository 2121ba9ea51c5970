"""The hand-written RK4 of stanford_arm_sim.integrator."""
import numpy as np
import pytest

from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.integrator import rk4_hold, rk4_hold_vector

Q0 = np.array([0.3, 1.1, 0.7])
V0 = np.array([0.9, -0.7, 0.4])
TAU = np.array([5.0, 30.0, 20.0])


def _error(arm, h, duration, reference, friction=None):
    n = int(round(duration / h))
    q, v = rk4_hold(arm.model, arm.data, Q0, V0, TAU, h, n, friction)
    return np.linalg.norm(np.r_[q - reference[0], v - reference[1]])


@pytest.mark.parametrize("friction", [None, np.array([2.0, 3.0, 5.0])])
def test_rk4_is_fourth_order(friction):
    arm = StanfordArm()
    duration = 0.5
    reference = rk4_hold(arm.model, arm.data, Q0, V0, TAU, duration / 4096, 4096, friction)
    errors = [_error(arm, duration / n, duration, reference, friction) for n in (20, 40, 80)]
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    for r in ratios:
        assert 12.0 < r < 20.0, (errors, ratios)     # 2^4 = 16
    assert errors[-1] < 1e-7


def test_substeps_chain_single_steps_bit_for_bit():
    arm = StanfordArm()
    q4, v4 = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 4)
    q, v = Q0, V0
    for _ in range(4):
        q, v = rk4_hold(arm.model, arm.data, q, v, TAU, 0.0025, 1)
    np.testing.assert_array_equal(q, q4)
    np.testing.assert_array_equal(v, v4)


def test_zero_friction_vector_equals_no_friction_bit_for_bit():
    arm = StanfordArm()
    a = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 8)
    b = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 8, np.zeros(3))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_inputs_are_not_modified_and_results_are_new_arrays():
    arm = StanfordArm()
    q0, v0, tau = Q0.copy(), V0.copy(), TAU.copy()
    q, v = rk4_hold(arm.model, arm.data, q0, v0, tau, 0.0025, 4, np.ones(3))
    np.testing.assert_array_equal(q0, Q0)
    np.testing.assert_array_equal(v0, V0)
    np.testing.assert_array_equal(tau, TAU)
    assert q is not q0 and v is not v0


def test_one_step_matches_the_model_acceleration():
    """For a tiny step, (v1 - v0)/h is the ABA acceleration and (q1 - q0)/h is v0."""
    arm = StanfordArm(friction=[1.0, 2.0, 3.0])
    h = 1e-6
    q, v = rk4_hold(arm.model, arm.data, Q0, V0, TAU, h, 1, arm.friction)
    np.testing.assert_allclose((v - V0) / h, arm.forward_dynamics(Q0, V0, TAU), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose((q - Q0) / h, V0, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("friction", [None, np.array([2.0, 3.0, 5.0])])
@pytest.mark.parametrize("substeps", [1, 4])
def test_three_joint_float_path_equals_the_vector_definition_bit_for_bit(friction, substeps):
    """The float path (reused ABA argument arrays) against rk4_hold_vector from each state of a fixed
    trajectory under a changing torque: exactly the same bits, not merely close."""
    arm = StanfordArm()
    q, v = Q0, V0
    for k in range(200):
        tau = TAU * np.array([np.sin(0.05 * k), np.cos(0.03 * k), 1.0 - 0.01 * k])
        want = rk4_hold_vector(arm.model, arm.data, q, v, tau, 0.0025, substeps, friction)
        got = rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, substeps, friction)
        assert got[0].tobytes() == want[0].tobytes() and got[1].tobytes() == want[1].tobytes(), k
        q, v = got
