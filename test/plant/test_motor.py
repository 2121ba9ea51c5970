"""The optional DC motor model of the plant ((2.32)-(2.33)): its steady state against the closed form."""
import dataclasses

import numpy as np
import pytest

from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.motor import STANFORD_MOTORS, DcMotors
from stanford_arm_sim.plant import ArmSimulation, PlantConfig
from stanford_arm_sim.scenario import load_scenario

M = STANFORD_MOTORS


def test_motor_equations_at_steady_state():
    """u = R i + K_b N w; torque N K_t i; at steady state (no load) it only overcomes B_v."""
    u = np.array([12.0, -7.0, 3.0])
    w = M.steady_speed(u)
    np.testing.assert_allclose(w, M.gain * u / (M.emf_damping + np.array(M.viscous)))
    i = M.current(u, w)
    emf = np.array(M.back_emf) * np.array(M.ratio) * w
    np.testing.assert_allclose(u, np.array(M.resistance) * i + emf)                     # the armature circuit
    np.testing.assert_allclose(np.array(M.ratio) * np.array(M.torque_constant) * i, np.array(M.viscous) * w)
    np.testing.assert_allclose(M.torque(u, w), 0.0, atol=1e-12)
    np.testing.assert_allclose(M.voltage_for_torque(M.torque(u, 0.3 * w), 0.3 * w), u)
    # The assumed constants: stall torque at the voltage limit = the URDF's effort limits.
    np.testing.assert_allclose(M.gain * np.array(M.voltage_limit), [200.0, 200.0, 400.0])
    with pytest.raises(ValueError, match="resistance"):
        dataclasses.replace(M, resistance=(1.0, 0.0, 1.0))


def test_the_plant_under_constant_voltages_holds_the_closed_form_steady_state():
    """Joint 1 turning at w under u_1 = damping w / gain (no gravity on it, no Coriolis torque
    with joints 2 and 3 at rest), joints 2 and 3 held by the voltages that balance gravity and
    the centrifugal force: the plant stays at that steady state, with the back e.m.f. K_b N w."""
    sc = dataclasses.replace(load_scenario("step"), duration=1.0)
    sim = ArmSimulation(sc, PlantConfig(actuator="dc_motor"))
    q0 = sim.state.position.copy()
    w = 1.5
    v0 = np.array([w, 0.0, 0.0])
    arm = StanfordArm()
    hold = arm.inverse_dynamics(q0, v0, np.zeros(3))        # H 0 + f(q, v0) + g(q): joints 2, 3
    assert hold[0] == pytest.approx(0.0, abs=1e-9)
    u = (hold + M.damping * v0) / M.gain
    assert u[0] == pytest.approx(M.damping[0] * w / M.gain[0]) and np.all(np.abs(u) < M.voltage_limit)
    sim.state.velocity = v0.copy()
    for _ in range(sim.steps):
        sim.advance(u)
        np.testing.assert_allclose(sim.state.effort, u)     # the observed effort is the voltage applied
    np.testing.assert_allclose(sim.state.velocity, v0, atol=1e-6)
    np.testing.assert_allclose(sim.state.position[1:], q0[1:], atol=1e-6)
    assert sim.state.position[0] == pytest.approx(q0[0] + w * sc.duration, abs=1e-5)
    emf = M.back_emf[0] * M.ratio[0] * sim.state.velocity[0]
    assert emf == pytest.approx(M.back_emf[0] * M.ratio[0] * M.steady_speed(u)[0], rel=1e-6)


def test_power_failure_opens_the_armature_and_torque_default_is_unchanged():
    sc = load_scenario("power_failure")
    torque = ArmSimulation(sc)
    assert torque.config.actuator == "torque" and torque._motor is None
    assert ArmSimulation(sc, PlantConfig(actuator="dc_motor")).arm.effort_limit.tolist() == list(M.voltage_limit)
    with pytest.raises(ValueError, match="actuator"):
        PlantConfig(actuator="hydraulic").validate()
    with pytest.raises(ValueError, match="for 2 joints"):
        ArmSimulation(sc, PlantConfig(actuator="dc_motor", motors=DcMotors(*[(1.0, 1.0)] * 6)))
