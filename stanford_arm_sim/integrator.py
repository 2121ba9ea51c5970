"""Fourth-order Runge-Kutta for ``y'' = ABA(y, y', tau - B_v y')`` with the torque held.

Written out for this one system rather than as a generic ``f(t, x)`` solver:
no state stacking, no closures, the four ABA calls and a dozen vector
operations per substep. That is what keeps the loop within a small factor of
the bare ABA calls (see ``make bench``). For the three-joint arm the vector
operations are done on Python floats (:func:`_rk4_hold3`): numpy's per-call
overhead on a 3-vector is ten times the arithmetic, and the same IEEE
operations in the same order give the same bits.
"""
from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin

_stage = threading.local()


def rk4_hold(model, data, q, v, tau, h, substeps, friction=None):
    """Integrate ``substeps`` RK4 steps of length ``h`` from (q, v) under constant ``tau``.

    Returns new arrays (q, v); ``friction`` is the viscous coefficient vector B_v
    or None for none. Prismatic and revolute joints only (q and v alike).
    """
    if substeps >= 1 and isinstance(q, np.ndarray) and isinstance(v, np.ndarray) and q.shape == v.shape == (3,):
        return _rk4_hold3(model, data, q, v, tau, h, substeps, friction)
    return rk4_hold_vector(model, data, q, v, tau, h, substeps, friction)


def rk4_hold_vector(model, data, q, v, tau, h, substeps, friction=None):
    """:func:`rk4_hold` in numpy vector operations, for any number of joints: the definition that
    :func:`_rk4_hold3` follows element by element."""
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


def _stage_buffers():
    """This thread's three ABA argument arrays (q, v, tau) and a memoryview of each.

    ``pin.aba`` only reads its arguments during the call and returns a new
    array, so the stages can refill the same arrays: writing three floats
    through a memoryview costs a quarter of building a new array from them.
    One set per thread, since a Dask or thread-pool sweep may integrate in
    several threads at once.
    """
    try:
        return _stage.buffers
    except AttributeError:
        arrays = (np.zeros(3), np.zeros(3), np.zeros(3))
        _stage.buffers = arrays + tuple(memoryview(a) for a in arrays)
        return _stage.buffers


def _rk4_hold3(model, data, q, v, tau, h, substeps, friction):
    """:func:`rk4_hold_vector` for three joints, bit for bit: each numpy expression, per element.

    Stage k's velocity is (w, x, y)[k-2], its acceleration a<k><joint>; the ABA
    arguments are this thread's reused arrays (:func:`_stage_buffers`), filled
    in place, and only the result becomes new arrays.
    """
    aba = pin.aba
    qb, vb, tb, qm, vm, tm = _stage_buffers()
    h2 = 0.5 * h
    h6 = h / 6.0
    q0, q1, q2 = q.tolist()
    v0, v1, v2 = v.tolist()
    if friction is not None:
        t0, t1, t2 = np.asarray(tau, dtype=float).tolist()
        f0, f1, f2 = np.asarray(friction, dtype=float).tolist()
        tau = tb
    for _ in range(substeps):
        qm[0], qm[1], qm[2] = q0, q1, q2
        vm[0], vm[1], vm[2] = v0, v1, v2
        if friction is not None:
            tm[0], tm[1], tm[2] = t0 - f0 * v0, t1 - f1 * v1, t2 - f2 * v2
        a10, a11, a12 = aba(model, data, qb, vb, tau).tolist()
        w0, w1, w2 = v0 + h2 * a10, v1 + h2 * a11, v2 + h2 * a12
        qm[0], qm[1], qm[2] = q0 + h2 * v0, q1 + h2 * v1, q2 + h2 * v2
        vm[0], vm[1], vm[2] = w0, w1, w2
        if friction is not None:
            tm[0], tm[1], tm[2] = t0 - f0 * w0, t1 - f1 * w1, t2 - f2 * w2
        a20, a21, a22 = aba(model, data, qb, vb, tau).tolist()
        x0, x1, x2 = v0 + h2 * a20, v1 + h2 * a21, v2 + h2 * a22
        qm[0], qm[1], qm[2] = q0 + h2 * w0, q1 + h2 * w1, q2 + h2 * w2
        vm[0], vm[1], vm[2] = x0, x1, x2
        if friction is not None:
            tm[0], tm[1], tm[2] = t0 - f0 * x0, t1 - f1 * x1, t2 - f2 * x2
        a30, a31, a32 = aba(model, data, qb, vb, tau).tolist()
        y0, y1, y2 = v0 + h * a30, v1 + h * a31, v2 + h * a32
        qm[0], qm[1], qm[2] = q0 + h * x0, q1 + h * x1, q2 + h * x2
        vm[0], vm[1], vm[2] = y0, y1, y2
        if friction is not None:
            tm[0], tm[1], tm[2] = t0 - f0 * y0, t1 - f1 * y1, t2 - f2 * y2
        a40, a41, a42 = aba(model, data, qb, vb, tau).tolist()
        q0 = q0 + h6 * (v0 + 2.0 * (w0 + x0) + y0)
        q1 = q1 + h6 * (v1 + 2.0 * (w1 + x1) + y1)
        q2 = q2 + h6 * (v2 + 2.0 * (w2 + x2) + y2)
        v0 = v0 + h6 * (a10 + 2.0 * (a20 + a30) + a40)
        v1 = v1 + h6 * (a11 + 2.0 * (a21 + a31) + a41)
        v2 = v2 + h6 * (a12 + 2.0 * (a22 + a32) + a42)
    return np.array((q0, q1, q2)), np.array((v0, v1, v2))
