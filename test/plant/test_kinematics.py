"""Closed-form kinematics (stanford_arm_sim.kinematics) against Pinocchio's forward kinematics."""

import numpy as np
import pytest

from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.dh import STANFORD_DH
from stanford_arm_sim.kinematics import UnreachableError, forward_position, inverse_position


def test_forward_position_equals_pinocchio(random_q):
    arm = StanfordArm()
    qs = random_q(arm, 100)
    batch = forward_position(qs)
    assert batch.shape == (100, 3)
    for q, p in zip(qs, batch):
        np.testing.assert_allclose(forward_position(q), arm.tool_position(q), atol=1e-12)
        np.testing.assert_array_equal(p, forward_position(q))


def test_inverse_round_trips_on_random_reachable_points(rng):
    """The solution with q2 in [0, pi] is unique, so IK(FK(q)) = q for such q within the limits."""
    lo1, hi1 = STANFORD_DH[0].lower, STANFORD_DH[0].upper
    lo3, hi3 = STANFORD_DH[2].lower, STANFORD_DH[2].upper
    for _ in range(200):
        q = np.array([rng.uniform(lo1, hi1), rng.uniform(0.05, STANFORD_DH[1].upper), rng.uniform(lo3, hi3)])
        p = forward_position(q)
        q_ik = inverse_position(p)
        np.testing.assert_allclose(q_ik, q, atol=1e-9)
        np.testing.assert_allclose(forward_position(q_ik), p, atol=1e-12)


def test_mirrored_configuration_is_returned_only_when_the_first_is_out_of_limits(rng):
    """Every joint vector within the limits reaches a point IK accepts; q2 >= 0 is preferred."""
    arm = StanfordArm()
    for _ in range(200):
        q = arm.lower + (arm.upper - arm.lower) * rng.random(3)
        p = forward_position(q)
        q_ik = inverse_position(p)
        np.testing.assert_allclose(forward_position(q_ik), p, atol=1e-9)
        assert np.all(q_ik >= arm.lower) and np.all(q_ik <= arm.upper)
        # The other configuration reaching p: q2 -> -q2, q1 turned so that the shoulder offset still points at p.
        rs, d2 = np.sin(q[1]) * q[2], STANFORD_DH[1].d
        twin_q1 = (q[0] + np.arctan2(d2, rs) - np.arctan2(d2, -rs) + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(forward_position([twin_q1, -q[1], q[2]]), p, atol=1e-12)
        if q[1] < 0 and abs(twin_q1) <= arm.upper[0]:
            assert q_ik[1] > 0          # the preferred configuration was available
        elif q[1] < 0:
            np.testing.assert_allclose(q_ik, q, atol=1e-9)   # only the mirrored one was


def test_the_dissertation_goal_is_reachable():
    p = np.array([0.3, 0.5, 0.5])
    q = inverse_position(p)
    np.testing.assert_allclose(forward_position(q), p, atol=1e-12)
    assert STANFORD_DH[2].lower <= q[2] <= STANFORD_DH[2].upper


@pytest.mark.parametrize("point, reason", [
    ((0.1, 0.1, 0.1), "shoulder offset"),          # the regulation experiment's point: inside d2
    ((0.0, 0.0, 1.0), "shoulder offset"),          # on the base axis
    ((3.0, 0.0, 0.0), "joint_3"),                   # beyond the longest stroke
    ((0.1, 0.154, 0.512), "joint_3"),               # nearer the shoulder than the shortest stroke
])
def test_unreachable_points_raise_with_a_reason(point, reason):
    with pytest.raises(UnreachableError, match=reason):
        inverse_position(point)


def test_a_point_needing_joint_2_beyond_its_limit_in_both_configurations_is_unreachable():
    beyond = STANFORD_DH[1].upper + 0.05       # boom pointing almost straight down
    with pytest.raises(UnreachableError, match="joint_2"):
        inverse_position(forward_position([0.0, beyond, 0.8]))


def test_a_point_needing_joint_1_beyond_its_limit_in_both_configurations_is_unreachable():
    # Boom almost vertical (tiny q2), heading into the +-170 deg dead zone of joint 1:
    # both configurations need |q1| > 170 deg.
    p = forward_position([3.1, 0.006, 0.8])
    with pytest.raises(UnreachableError, match="joint_1.*mirrored arm: joint_1"):
        inverse_position(p)


def test_a_reachable_point_needing_the_mirrored_arm_is_accepted():
    q = np.array([0.3, -0.8, 0.9])            # q2 >= 0 twin would need q1 beyond 170 deg
    np.testing.assert_allclose(inverse_position(forward_position(q)), q, atol=1e-12)


def test_unreachable_error_is_a_value_error():
    assert issubclass(UnreachableError, ValueError)
