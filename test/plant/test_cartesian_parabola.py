"""The parabolic motion of Sec. 3.3.2 is an end-effector parabola in the base frame (issue 10)."""
import numpy as np
import pytest

from stanford_arm_sim import trajectories
from stanford_arm_sim.kinematics import UnreachableError, forward_position, jacobian
from stanford_arm_sim.scenario import load_scenario

T = 0.01


def _segment(scenario):
    """Sample indices and the arguments of the scenario's cartesian_parabola segment."""
    t0 = scenario.preamble
    for seg in scenario.segments:
        if seg["type"] == "cartesian_parabola":
            ks = np.arange(int(round(t0 / T)), int(round((t0 + seg["duration"]) / T)) + 1)
            return ks, seg
        t0 += seg["duration"]
    raise AssertionError("no cartesian_parabola segment")


def test_the_bundled_parabolic_motion_is_a_parabola_in_the_base_frame():
    sc = load_scenario("parabolic")
    ref = sc.reference(T)
    ks, seg = _segment(sc)
    p = forward_position(ref.position[ks])
    p0, p1 = p[0], p[-1]
    np.testing.assert_allclose(p1, seg["args"]["end_cartesian"], atol=1e-9)
    # In the vertical plane through p0 and p1 ...
    chord = (p1 - p0) * np.array([1.0, 1.0, 0.0])
    horizontal = chord / np.linalg.norm(chord)
    normal = np.cross(horizontal, [0.0, 0.0, 1.0])
    np.testing.assert_allclose((p - p0) @ normal, 0.0, atol=1e-9)
    # ... z is a quadratic function of the horizontal coordinate: a parabola, opening downwards,
    # whose vertex is `height` above the chord at its middle.
    w = (p - p0) @ horizontal
    coeffs, residual, *_ = np.polyfit(w, p[:, 2], 2, full=True)
    assert np.max(np.abs(np.polyval(coeffs, w) - p[:, 2])) < 1e-9
    assert coeffs[0] < 0
    mid = 0.5 * w[-1]
    chord_z = p0[2] + (p1[2] - p0[2]) * mid / w[-1]
    assert np.polyval(coeffs, mid) - chord_z == pytest.approx(seg["args"]["height"], abs=1e-9)


def test_joint_velocities_and_accelerations_are_the_derivatives_and_smooth():
    sc = load_scenario("parabolic")
    ref = sc.reference(T)
    ks, _ = _segment(sc)
    q, qd, qdd = ref.position[ks], ref.velocity[ks], ref.acceleration[ks]
    # Central differences of the sampled reference agree with its analytic derivatives.
    np.testing.assert_allclose((q[2:] - q[:-2]) / (2 * T), qd[1:-1], atol=2e-3 * np.abs(qd).max())
    np.testing.assert_allclose((qd[2:] - qd[:-2]) / (2 * T), qdd[1:-1], atol=2e-2 * np.abs(qdd).max())
    # The tool's velocity is J q': what the Cartesian path asks for.
    pd = np.array([jacobian(a) @ b for a, b in zip(q, qd)])
    assert np.all(np.abs(pd[[0, -1]]) < 1e-12)          # rest to rest
    # No acceleration jumps: zero at both ends, and per sample it changes by less than 15 % of its
    # peak (measured 9-10 %, T times the jerk); the joint-space bang-bang motion jumps by twice its
    # peak at the middle.
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-9)
    def jump_ratio(acc):
        return (np.abs(np.diff(acc, axis=0)).max(axis=0) / np.abs(acc).max(axis=0)).max()
    assert jump_ratio(qdd) < 0.15
    assert jump_ratio(load_scenario("parabolic_joint").reference(T).acceleration[ks]) > 1.5


def test_a_path_the_arm_cannot_follow_is_refused():
    q0 = np.array([0.0, 0.6, 0.6])
    tau = np.linspace(0.0, 1.0, 11)
    with pytest.raises(UnreachableError):   # through the z axis: inside the shoulder offset
        trajectories.cartesian_parabola(q0, tau, 1.0, end_cartesian=[-0.3, -0.15, 0.9], height=0.0)
    with pytest.raises(UnreachableError, match="not at the segment's start"):   # the mirrored arm
        trajectories.cartesian_parabola(np.array([np.pi - 0.2, -0.6, 0.6]) * np.array([1, 1, 1]), tau, 1.0,
                                        end_cartesian=[0.3, 0.2, 0.9], height=0.1)
