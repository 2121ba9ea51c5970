"""The gain on the lines from Theorem 5.1: the least p that satisfies (5.10) for what the law knows.

With the control (5.7) and the disturbance of (5.8), the surface obeys
``s' = -g p sgn(s) + v`` and the reaching condition (5.5) holds while
``g p > |v|`` (5.10; ``g``: how much of the switching term reaches s', 1 with an
exact b^p). Sec. 5.3.1 (iii) asks for p "as small as possible, while still
satisfying (5.10)". The law knows its model (the bare arm, inertia H^ =
(1 + inertia_error) H, a^p and b^p as :class:`.vsc.Vsc` computes them), the task's
reference, and the load the text states (the scenario's grasp events: the
dissertation's 5.4 kg). On the reference (e1 = e2 = 0, w = 0) the law commands
its equivalent control ``u_i = H^_ii y''_d,i + n_i + (1 + e) sum_(j!=i) H_ij y''_d,j``;
the arm, with or without the load, answers with ``y'' = M^-1 (u - n_L)``, so

    v_i = y''_d,i - y''_i,     g_i = (M^-1)_ii H^_ii,

and the bound of joint i is ``max |v_i| / g_i`` over the reference's samples
and the loads (none, and each grasp of the task). Evaluated on the reference,
not on the states the law visits: the part of v that grows with the tracking
error (the 10 % of ``c e2``) is left to the margin a sampled law keeps anyway.
"""
from __future__ import annotations

import math

import numpy as np

from stanford_arm_sim.arm import Payload, StanfordArm


def disturbance_bound(reference, inertia_error: float, payloads=(), joints: int = 3) -> np.ndarray:
    """``max |v_i| / g_i`` per joint (see the module docstring) along ``reference`` (rows of
    position, velocity, acceleration), for the bare arm and each of ``payloads``."""
    model, plant = StanfordArm(joints=joints), StanfordArm(joints=joints)
    scale = 1.0 + inertia_error
    out = np.zeros(joints)
    for payload in (None, *payloads):
        if payload is None:
            plant.detach_payload()
        else:
            plant.attach_payload(payload)
        for q, qd, qdd in zip(reference.position, reference.velocity, reference.acceleration):
            h = model.mass_matrix(q)
            u = scale * (h @ qdd) + model.nonlinear_effects(q, qd)
            m = plant.mass_matrix(q)
            acc = np.linalg.solve(m, u - plant.nonlinear_effects(q, qd))
            gain = np.diag(np.linalg.inv(m)) * scale * np.diag(h)
            out = np.maximum(out, np.abs(qdd - acc) / gain)
    return out


def scenario_bound(scenario, period: float, inertia_error: float) -> np.ndarray:
    """:func:`disturbance_bound` for a scenario: its reference and its grasps (the loads it states)."""
    loads = [Payload.cube(ev.mass, ev.side) for ev in scenario.events(period) if ev.kind == "grasp"]
    return disturbance_bound(scenario.reference(period), inertia_error, loads, scenario.joints)


def line_gain(bound: float, p_small: float, p_max: float, step: float = 0.1) -> float:
    """The least gain on ``step``'s grid strictly above ``bound`` (5.10), at least ``p_small`` (the small
    positive p that suffices without disturbance) and at most ``p_max`` (where (5.10) cannot be met)."""
    p = round((math.floor(bound / step) + 1) * step, 10)
    if p <= bound:                      # bound on the grid itself (bound / step rounded down one short)
        p = round(p + step, 10)
    return float(min(p_max, max(p_small, p)))
