"""Fourth-order Runge-Kutta for ``y'' = ABA(y, y', tau - B_v y')`` with the torque held.

Written out for this one system rather than as a generic ``f(t, x)`` solver:
no state stacking, no closures, the four ABA calls and a dozen vector
operations per substep. That is what keeps the loop within a small factor of
the bare ABA calls (see ``make bench``).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin


def rk4_hold(model, data, q, v, tau, h, substeps, friction=None):
    """Integrate ``substeps`` RK4 steps of length ``h`` from (q, v) under constant ``tau``.

    Returns new arrays (q, v); ``friction`` is the viscous coefficient vector B_v
    or None for none. Prismatic and revolute joints only (q and v alike).
    """
    aba = pin.aba
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(substeps):
        if friction is None:
            a1 = aba(model, data, q, v, tau)
            v2 = v + h2 * a1
            a2 = aba(model, data, q + h2 * v, v2, tau)
            v3 = v + h2 * a2
            a3 = aba(model, data, q + h2 * v2, v3, tau)
            v4 = v + h * a3
            a4 = aba(model, data, q + h * v3, v4, tau)
        else:
            a1 = aba(model, data, q, v, tau - friction * v)
            v2 = v + h2 * a1
            a2 = aba(model, data, q + h2 * v, v2, tau - friction * v2)
            v3 = v + h2 * a2
            a3 = aba(model, data, q + h2 * v2, v3, tau - friction * v3)
            v4 = v + h * a3
            a4 = aba(model, data, q + h * v3, v4, tau - friction * v4)
        q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v
