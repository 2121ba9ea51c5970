"""Rigid-body model of the Stanford arm (stanford_arm_sim.arm): each algorithm checked against another."""
import math

import numpy as np
import pinocchio as pin
import pytest

from stanford_arm_sim.arm import Payload, StanfordArm
from stanford_arm_sim.dh import STANFORD_DH, joint_names
from stanford_arm_sim.integrator import rk4_hold
from stanford_arm_sim.kinematics import forward_position

G = 9.81


def dh_transform(theta, d, a, alpha):
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), written out by hand."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def dh_frames(q):
    """Base-frame poses of DH frames 1..n for joint vector q, by the DH product."""
    T = np.eye(4)
    out = []
    for link, qi in zip(STANFORD_DH, q):
        if link.kind == "revolute":
            T = T @ dh_transform(link.theta + qi, link.d, link.a, link.alpha)
        else:
            T = T @ dh_transform(link.theta, link.d + qi, link.a, link.alpha)
        out.append(T)
    return out


def energy(arm, q, v):
    """Kinetic 0.5 v'Hv (armature included) plus Pinocchio's potential energy."""
    return 0.5 * v @ arm.mass_matrix(q) @ v + pin.computePotentialEnergy(arm.model, arm.data, q)


def tool_jacobian(q, eps=1e-6):
    """d p / d q of the closed-form tool position, by central differences."""
    q = np.asarray(q, dtype=float)
    cols = []
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = eps
        cols.append((forward_position(q + dq) - forward_position(q - dq)) / (2 * eps))
    return np.array(cols).T


# -- construction -------------------------------------------------------------
@pytest.mark.parametrize("joints", [3, 6])
def test_model_builds_with_dh_names_and_limits(joints):
    arm = StanfordArm(joints)
    assert arm.model.nq == arm.model.nv == joints
    assert arm.joint_names == joint_names(joints)
    assert [arm.model.names[i] for i in range(1, joints + 1)] == list(arm.joint_names)
    np.testing.assert_array_equal(arm.lower, [link.lower for link in STANFORD_DH[:joints]])
    np.testing.assert_array_equal(arm.upper, [link.upper for link in STANFORD_DH[:joints]])
    np.testing.assert_array_equal(arm.model.armature, [link.motor_inertia for link in STANFORD_DH[:joints]])
    assert arm.model.gravity.linear.tolist() == [0.0, 0.0, -G]


@pytest.mark.parametrize("joints", [1, 2, 4, 7])
def test_other_joint_counts_are_refused(joints):
    with pytest.raises(ValueError, match="joints must be 3"):
        StanfordArm(joints)


@pytest.mark.parametrize("friction", [[1.0, 2.0], [1.0, -0.1, 0.0], [0.0, np.nan, 0.0], [np.inf, 0, 0]])
def test_bad_friction_is_refused(friction):
    with pytest.raises(ValueError, match="friction"):
        StanfordArm(friction=friction)


@pytest.mark.parametrize("mass, side", [(0.0, 0.1), (5.4, 0.0), (-1.0, 0.1), (np.nan, 0.1)])
def test_bad_cube_is_refused(mass, side):
    with pytest.raises(ValueError, match="positive"):
        Payload.cube(mass, side)


# -- DH convention: a joint vector means the same pose as in any DH tool --------
@pytest.mark.parametrize("joints", [3, 6])
def test_link_frames_match_hand_written_dh_product(joints, random_q):
    arm = StanfordArm(joints)
    ids = [arm.model.getFrameId(f"link_{i}") for i in range(1, joints + 1)]
    for q in random_q(arm, 25):
        pin.framesForwardKinematics(arm.model, arm.data, q)
        for i, (fid, T) in enumerate(zip(ids, dh_frames(q)), start=1):
            np.testing.assert_allclose(arm.data.oMf[fid].homogeneous, T, atol=1e-12, err_msg=f"link_{i} at {q}")
        np.testing.assert_allclose(arm.tool_position(q), dh_frames(q)[-1][:3, 3], atol=1e-12)


def test_zero_pose_is_the_dh_zero_pose():
    arm = StanfordArm(6)
    q = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    d1, d2, d6 = STANFORD_DH[0].d, STANFORD_DH[1].d, STANFORD_DH[5].d
    # Boom vertical: the tool is straight above the shoulder, offset d2 along y.
    np.testing.assert_allclose(arm.tool_position(q), [0.0, d2, d1 + 0.5 + d6], atol=1e-12)


def test_six_joint_model_reduces_to_three_joint_model(random_q, rng):
    """The wrist does not change where frame 3 is; with the wrist's mass the dynamics differ."""
    arm3, arm6 = StanfordArm(3), StanfordArm(6)
    fid = arm6.model.getFrameId("link_3")
    for q in random_q(arm6, 10):
        pin.framesForwardKinematics(arm6.model, arm6.data, q)
        np.testing.assert_allclose(arm6.data.oMf[fid].translation, arm3.tool_position(q[:3]), atol=1e-12)
    q = random_q(arm6, 1)[0]
    assert not np.allclose(arm6.gravity(q)[:3], arm3.gravity(q[:3]))


# -- inertia matrix -------------------------------------------------------------
@pytest.mark.parametrize("joints", [3, 6])
def test_mass_matrix_symmetric_positive_definite(joints, random_q):
    arm = StanfordArm(joints)
    for q in random_q(arm, 60):
        H = arm.mass_matrix(q)
        np.testing.assert_array_equal(H, H.T)
        eig = np.linalg.eigvalsh(H)
        assert eig.min() > 0.0, f"H not positive definite at {q}: {eig}"
        # Every diagonal entry carries at least the motor inertia.
        assert np.all(np.diag(H) >= arm.model.armature - 1e-12)


@pytest.mark.parametrize("joints", [3, 6])
@pytest.mark.parametrize("with_payload", [False, True])
def test_mass_matrix_equals_rnea_columns(joints, with_payload, random_q, rng):
    """H e_j = RNEA(q, v, e_j) - RNEA(q, v, 0): friction and bias cancel in the difference."""
    arm = StanfordArm(joints, friction=rng.uniform(0.5, 5.0, joints))
    if with_payload:
        arm.attach_payload(Payload.cube(5.4, 0.1))
    for q in random_q(arm, 10):
        v = rng.normal(0.0, 1.0, joints)
        bias = arm.inverse_dynamics(q, v, np.zeros(joints))
        cols = np.array([arm.inverse_dynamics(q, v, e) - bias for e in np.eye(joints)]).T
        np.testing.assert_allclose(arm.mass_matrix(q), cols, atol=1e-10)


@pytest.mark.parametrize("joints", [3, 6])
def test_armature_is_on_the_diagonal(joints, random_q):
    with_m, without = StanfordArm(joints), StanfordArm(joints, motor_inertia=False)
    jm = np.array([link.motor_inertia for link in STANFORD_DH[:joints]])
    for q in random_q(with_m, 10):
        np.testing.assert_allclose(with_m.mass_matrix(q) - without.mass_matrix(q), np.diag(jm), atol=1e-12)
        # Armature is inertia only: it adds nothing to gravity.
        np.testing.assert_allclose(with_m.gravity(q), without.gravity(q), atol=1e-12)


# -- RNEA and ABA are inverses --------------------------------------------------
@pytest.mark.parametrize("joints", [3, 6])
@pytest.mark.parametrize("friction", [False, True])
@pytest.mark.parametrize("with_payload", [False, True])
def test_rnea_and_aba_are_inverse(joints, friction, with_payload, random_q, rng):
    arm = StanfordArm(joints, friction=rng.uniform(0.5, 5.0, joints) if friction else None)
    if with_payload:
        arm.attach_payload(Payload.cube(5.4, 0.1))
    for q in random_q(arm, 15):
        v = rng.normal(0.0, 1.5, joints)
        a = rng.normal(0.0, 3.0, joints)
        tau = arm.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(arm.forward_dynamics(q, v, tau), a, atol=1e-9)
        tau2 = rng.normal(0.0, 20.0, joints)
        np.testing.assert_allclose(arm.inverse_dynamics(q, v, arm.forward_dynamics(q, v, tau2)), tau2, atol=1e-9)
        # Same equation, by CRBA: tau = H a + f + g + B v.
        b = arm.friction * v
        np.testing.assert_allclose(tau, arm.mass_matrix(q) @ a + arm.nonlinear_effects(q, v) + b, atol=1e-9)


def test_friction_is_viscous_and_only_in_the_velocity_term(random_q, rng):
    B = np.array([1.5, 2.5, 4.0])
    rough, smooth = StanfordArm(friction=B), StanfordArm()
    for q in random_q(rough, 5):
        v, a = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(rough.inverse_dynamics(q, v, a) - smooth.inverse_dynamics(q, v, a), B * v,
                                   atol=1e-12)
        np.testing.assert_allclose(rough.inverse_dynamics(q, np.zeros(3), a), smooth.inverse_dynamics(q, np.zeros(3), a),
                                   atol=1e-12)


# -- gravity --------------------------------------------------------------------
def test_gravity_is_the_gradient_of_the_potential_energy(random_q):
    arm = StanfordArm()
    eps = 1e-6
    for q in random_q(arm, 10):
        grad = []
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = eps
            grad.append((pin.computePotentialEnergy(arm.model, arm.data, q + dq)
                         - pin.computePotentialEnergy(arm.model, arm.data, q - dq)) / (2 * eps))
        np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-6)
        np.testing.assert_allclose(arm.gravity(q), arm.inverse_dynamics(q, np.zeros(3), np.zeros(3)), atol=1e-12)
        np.testing.assert_allclose(arm.nonlinear_effects(q, np.zeros(3)), arm.gravity(q), atol=1e-12)


def test_gravity_facts_of_stanford_arm_md():
    arm = StanfordArm()
    g = arm.gravity([0.0, 0.0, 0.5])
    assert g[2] == pytest.approx(4.25 * G, abs=1e-9)       # 41.7 N: the boom's own weight
    assert round(g[2], 1) == 41.7
    assert g[1] == pytest.approx(0.0, abs=1e-12)           # boom vertical
    assert g[0] == pytest.approx(0.0, abs=1e-12)           # joint 1 axis is vertical: never loaded
    g = arm.gravity([0.0, math.pi / 2, 0.5])
    assert abs(g[1]) == pytest.approx(6.03, abs=0.005)
    # ... which is the boom's weight times its COM lever arm behind the shoulder (q3 - 0.6447).
    assert abs(g[1]) == pytest.approx(4.25 * G * (0.6447 - 0.5), rel=1e-9)
    assert g[2] == pytest.approx(0.0, abs=1e-9)            # boom horizontal


# -- payload --------------------------------------------------------------------
def test_payload_changes_gravity_by_its_weight_times_the_tool_jacobian(random_q):
    """g_load - g_bare = m * 9.81 * dz_tool/dq: the load hangs at the origin of frame 3."""
    arm = StanfordArm()
    m = 5.4
    for q in random_q(arm, 10, margin=0.01):
        bare = arm.gravity(q)
        arm.attach_payload(Payload.cube(m, 0.1))
        loaded = arm.gravity(q)
        arm.detach_payload()
        np.testing.assert_allclose(loaded - bare, m * G * tool_jacobian(q)[2], atol=1e-6)
    g = StanfordArm()
    g.attach_payload(Payload.cube(m, 0.1))
    assert g.gravity([0.0, 0.0, 0.5])[2] == pytest.approx((4.25 + m) * G, abs=1e-9)


def test_payload_changes_inertia_by_point_mass_plus_cube_rotation(random_q):
    """H_load - H_bare = m Jp'Jp + (m s^2/6) Jw'Jw with Jw = [z0, z1, 0] from the DH frames."""
    arm = StanfordArm()
    m, s = 5.4, 0.1
    for q in random_q(arm, 10, margin=0.01):
        bare = arm.mass_matrix(q)
        arm.attach_payload(Payload.cube(m, s))
        loaded = arm.mass_matrix(q)
        arm.detach_payload()
        Jp = tool_jacobian(q)
        Jw = np.column_stack([[0.0, 0.0, 1.0], dh_frames(q)[0][:3, 2], np.zeros(3)])
        np.testing.assert_allclose(loaded - bare, m * Jp.T @ Jp + m * s * s / 6 * Jw.T @ Jw, atol=1e-6)


def test_detach_restores_the_bare_arm_exactly(random_q):
    arm, fresh = StanfordArm(), StanfordArm()
    qs = random_q(arm, 5)
    before = [(arm.gravity(q), arm.mass_matrix(q)) for q in qs]
    arm.attach_payload(Payload.cube(5.4, 0.1))
    assert arm.payload is not None
    assert not np.allclose(arm.gravity(qs[0]), before[0][0])
    # Grasping twice replaces the load, it does not add a second one.
    arm.attach_payload(Payload.cube(5.4, 0.1))
    np.testing.assert_allclose(arm.gravity([0.0, 0.0, 0.5])[2], (4.25 + 5.4) * G, atol=1e-9)
    arm.detach_payload()
    assert arm.payload is None
    for q, (g, H) in zip(qs, before):
        np.testing.assert_array_equal(arm.gravity(q), g)
        np.testing.assert_array_equal(arm.mass_matrix(q), H)
        np.testing.assert_array_equal(arm.gravity(q), fresh.gravity(q))


# -- energy ---------------------------------------------------------------------
def _moving_state():
    return np.array([0.3, 1.3, 0.8]), np.array([0.8, -0.6, 0.3])


def test_energy_is_conserved_without_torque_or_friction():
    """(Pinocchio does not enforce joint limits; only the plant's end stops do, so the free fall
    may leave the stroke: the mechanics are still those of the model.)"""
    arm = StanfordArm()
    q, v = _moving_state()
    e0 = energy(arm, q, v)
    kinetic0 = 0.5 * v @ arm.mass_matrix(q) @ v
    drift, kinetic = [], []
    for _ in range(200):                      # 2 s in 10 ms holds of 4 RK4 steps of 2.5 ms
        q, v = rk4_hold(arm.model, arm.data, q, v, np.zeros(3), 0.0025, 4)
        drift.append(energy(arm, q, v) - e0)
        kinetic.append(0.5 * v @ arm.mass_matrix(q) @ v)
    assert np.max(np.abs(drift)) < 1e-8 * abs(e0)
    # Not a trivial motion: kinetic and potential energy were exchanged many times over the tolerance.
    assert np.ptp(kinetic) > 1.0 and abs(kinetic[-1] - kinetic0) > 0.1


def test_a_held_torque_does_exactly_its_work():
    """Under a constant torque tau0, E - tau0'q is conserved (the torque path of the integrator)."""
    arm = StanfordArm()
    q, v = _moving_state()
    tau0 = arm.gravity(q) + np.array([3.0, -2.0, 10.0])
    e0 = energy(arm, q, v) - tau0 @ q
    for _ in range(100):
        q, v = rk4_hold(arm.model, arm.data, q, v, tau0, 0.0025, 4)
        assert energy(arm, q, v) - tau0 @ q == pytest.approx(e0, abs=1e-8 * abs(e0))


def test_friction_dissipates_exactly_the_viscous_power():
    """E(T) - E(0) = -int v'Bv dt, and E never increases."""
    B = np.array([2.0, 3.0, 5.0])
    arm = StanfordArm(friction=B)
    q, v = _moving_state()
    h = 0.0025
    e = [energy(arm, q, v)]
    power = [v @ (B * v)]
    for _ in range(800):
        q, v = rk4_hold(arm.model, arm.data, q, v, np.zeros(3), h, 1, friction=B)
        e.append(energy(arm, q, v))
        power.append(v @ (B * v))
    e, power = np.array(e), np.array(power)
    assert np.all(np.diff(e) <= 1e-9)
    dissipated = np.sum(0.5 * (power[1:] + power[:-1])) * h
    assert dissipated > 0.5
    assert e[-1] - e[0] == pytest.approx(-dissipated, rel=1e-4)


def test_inertia_row_is_the_row_of_the_mass_matrix():
    from stanford_arm_sim.arm import StanfordArm

    arm = StanfordArm()
    for q in ([0.1, 0.7, 0.5], [-1.0, 1.4, 0.9]):
        H = arm.mass_matrix(q)
        for j in range(3):
            assert arm.inertia_row(q, j) == H[j].tolist()


def test_each_arm_has_its_own_copy_of_the_model(random_q):
    """Arms copy one model built per process: a payload on one arm changes neither another arm nor a
    later one, and each computes the same bits as a model parsed from the URDF itself."""
    a, b = StanfordArm(), StanfordArm()
    a.attach_payload(Payload.cube(5.4, 0.1))
    c = StanfordArm()
    parsed = pin.buildModelFromXML(c.urdf)
    parsed.gravity.linear = np.array(c.model.gravity.linear)
    parsed.armature = np.array(c.model.armature)
    v, tau = np.array([0.3, -0.2, 0.1]), np.array([1.0, 20.0, 5.0])
    for q in random_q(c, 5):
        want = pin.aba(parsed, parsed.createData(), q, v, tau)
        for arm in (b, c):
            assert arm.model.inertias[3] == parsed.inertias[3]
            assert pin.aba(arm.model, arm.data, q, v, tau).tobytes() == want.tobytes()
    assert not a.model.inertias[3] == parsed.inertias[3]
