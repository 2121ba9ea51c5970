"""Fourth-order Runge-Kutta for ``y'' = ABA(y, y', tau - B_v y')`` with the torque held.

Written out for this one system rather than as a generic ``f(t, x)`` solver:
no state stacking, no closures, the four ABA calls and a dozen vector
operations per substep. That is what keeps the loop within a small factor of
the bare ABA calls (see ``make bench``). :func:`rk4_hold_vector` is the
definition, in numpy. The plant's path (:func:`rk4_hold` on arrays) does the
vector operations between two ABA calls in one compiled call
(:func:`_stage`, compiled by numba): numpy's per-call overhead on a 3-vector
is ten times the arithmetic, and so was Python's on floats, element by
element (docs/decisions.md, 2026-12-22). The same IEEE operations in the same
order give the same bits.
"""
from __future__ import annotations

import threading
import warnings
from functools import lru_cache

import numpy as np
import pinocchio as pin

from arm_networks import jit

_scratch = threading.local()


def rk4_hold(model, data, q, v, tau, h, substeps, friction=None):
    """Integrate ``substeps`` RK4 steps of length ``h`` from (q, v) under constant ``tau``.

    Returns new arrays (q, v); ``friction`` is the viscous coefficient vector B_v
    or None for none. Prismatic and revolute joints only (q and v alike).
    """
    if (substeps >= 1 and isinstance(q, np.ndarray) and isinstance(v, np.ndarray)
            and q.ndim == 1 and q.shape == v.shape):
        return _rk4_hold_compiled(model, data, q, v, tau, h, substeps, friction)
    return rk4_hold_vector(model, data, q, v, tau, h, substeps, friction)


def rk4_hold_vector(model, data, q, v, tau, h, substeps, friction=None):
    """:func:`rk4_hold` in numpy vector operations: the definition that
    :func:`_stage` follows element by element."""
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


# The scratch array's slots, n floats each (:func:`_stage`): the next ABA call's q, v and tau
# first (pin.aba reads views of them), the state at the substep's start, stages 2-4's velocities,
# stages 1-3's accelerations, the held torque and the friction; then four scalars.
_QA, _VA, _TA, _Q, _V, _W, _X, _Y, _A1, _A2, _A3, _TAU, _FRICTION, _SLOTS = range(14)
_H, _H2, _H6, _WITH_FRICTION, _SCALARS = range(5)


def _stage(s, a, i):
    """The vector operations of :func:`rk4_hold_vector` after its ABA call ``i`` (1-4) returned ``a``,
    element by element on the scratch array ``s``; ``i`` 0 starts a call's first substep from the
    state and the step ``h`` its caller wrote (``a`` unused), and works out ``h / 2`` and ``h / 6``.

    Each stage keeps what the rest of the substep needs (its acceleration, its velocity) and
    writes the next call's arguments; the fourth writes the new state, which the next substep
    starts from. With friction, the torque argument is ``tau - friction * v`` of the new
    velocity argument. Plain Python, run as numba compiles it (:func:`_compiled_stage`)."""
    n = (s.shape[0] - _SCALARS) // _SLOTS
    b = _SLOTS * n
    if i == 0:
        s[b + _H2] = 0.5 * s[b + _H]
        s[b + _H6] = s[b + _H] / 6.0
    h, h2, h6 = s[b + _H], s[b + _H2], s[b + _H6]
    qa, va, ta, q, v = _QA * n, _VA * n, _TA * n, _Q * n, _V * n
    w, x, y, a1, a2, a3 = _W * n, _X * n, _Y * n, _A1 * n, _A2 * n, _A3 * n
    # Stages 1-3 differ only in where they keep their acceleration and velocity, the velocity their
    # position argument steps with, and the step's fraction: (a1, w, v, h/2), (a2, x, w, h/2), (a3, y, x, h).
    acc, vel, prev = (a1, w, v) if i == 1 else (a2, x, w) if i == 2 else (a3, y, x)
    c = h if i == 3 else h2
    for j in range(n):
        if i == 0:
            s[qa + j] = s[q + j]
            s[va + j] = s[v + j]
        elif i <= 3:
            s[acc + j] = a[j]
            s[vel + j] = s[v + j] + c * a[j]
            s[qa + j] = s[q + j] + c * s[prev + j]
            s[va + j] = s[vel + j]
        else:
            s[q + j] = s[q + j] + h6 * (s[v + j] + 2.0 * (s[w + j] + s[x + j]) + s[y + j])
            s[v + j] = s[v + j] + h6 * (s[a1 + j] + 2.0 * (s[a2 + j] + s[a3 + j]) + a[j])
            s[qa + j] = s[q + j]
            s[va + j] = s[v + j]
        if s[b + _WITH_FRICTION] != 0.0:
            s[ta + j] = s[_TAU * n + j] - s[_FRICTION * n + j] * s[va + j]


@lru_cache(maxsize=None)
def kernel():
    """:func:`_stage` compiled by numba, cached on disk (:func:`arm_networks.jit.compiled`): compiled
    once per machine and source, then loaded from the cache; one per process."""
    return jit.compiled(_stage)


# Lanes of the start-up check (:func:`same_as_python`): one substep of this many joints at once.
CHECK_LANES = 64


def same_as_python(stage) -> bool:
    """Whether ``stage`` (compiled) gives :func:`_stage`'s bits, run as Python, on one substep with
    friction of :data:`CHECK_LANES` joints at once, from made-up states and accelerations spread
    over several magnitudes: an FMA or a reordered sum changes the last bit of some of them."""
    n = CHECK_LANES
    lanes = np.arange(1, n + 1, dtype=float)
    start = np.zeros(_SLOTS * n + _SCALARS)
    for slot in (_Q, _V, _TAU, _FRICTION):
        start[slot * n:(slot + 1) * n] = np.sin(lanes * (slot + 1.7)) * 10.0 ** (lanes % 5 - 2)
    start[_SLOTS * n + _H] = 0.0025
    start[_SLOTS * n + _WITH_FRICTION] = 1.0
    accelerations = [np.cos(lanes * k) * 10.0 ** (lanes % 7 - 3) for k in (1.3, 2.9, 4.1, 5.3)]
    compiled, python = start.copy(), start.copy()
    stage(compiled, compiled[:n], 0)
    _stage(python, python[:n], 0)
    for i, a in enumerate(accelerations, 1):
        stage(compiled, a, i)
        _stage(python, a, i)
    return compiled.tobytes() == python.tobytes()


@lru_cache(maxsize=None)
def _compiled_stage(n: int):
    """:func:`kernel`'s machine code for ``n`` joints, called without numba's dispatch
    (:func:`arm_networks.jit.entry_point`): it only unboxes, so it is given only the scratch
    arrays and pin.aba's results, never a caller's array.

    Checked once per process against :func:`_stage` as Python (:func:`same_as_python`). numba's
    disk cache is not keyed on how a kernel was compiled (:mod:`arm_networks.jit`): a copy
    compiled some other way would be loaded as it is. Such a copy is set aside with a warning and
    the stage compiled anew, in memory; a stage that still differs is refused."""
    s = np.zeros(_SLOTS * n + _SCALARS)
    for cache in (True, False):
        stage = jit.entry_point(kernel() if cache else jit.compiled(_stage, cache=False), (s, s[:n], 1))
        if same_as_python(stage):
            return stage
        if cache:
            warnings.warn("numba's cached copy of the plant's RK4 stage gives other bits than its source "
                          "(compiled with other options?): compiled anew, in memory; remove the cached copies "
                          "(stanford_arm_sim/__pycache__/integrator._stage-*.nbi, *.nbc) to keep this off "
                          "every start", RuntimeWarning, stacklevel=2)
    raise RuntimeError("numba's compiled RK4 stage gives other bits than its Python source "
                       "(stanford_arm_sim.integrator._stage); the plant cannot keep its results")


def _buffers(n: int):
    """This thread's scratch array for ``n`` joints, its views for the ABA arguments (q, v, tau), the
    state and the held torque and friction, and the compiled stage.

    ``pin.aba`` only reads its arguments during the call and returns a new array, so every stage
    can refill the same arrays. One set per thread, since a Dask or thread-pool sweep may
    integrate in several threads at once."""
    try:
        return _scratch.buffers[n]
    except AttributeError:
        _scratch.buffers = {}
    except KeyError:
        pass
    s = np.zeros(_SLOTS * n + _SCALARS)
    views = tuple(s[k * n:(k + 1) * n] for k in (_QA, _VA, _TA, _Q, _V, _TAU, _FRICTION))
    _scratch.buffers[n] = found = (_compiled_stage(n), s, *views)
    return found


def prepare(joints: int) -> None:
    """Compile the RK4 stage for ``joints`` joints, or load it from numba's cache, and make this
    thread's buffers. A plant calls it when it is built, so that its first step (a realtime run's
    first deadline) does not wait for numba."""
    _buffers(joints)


def _rk4_hold_compiled(model, data, q, v, tau, h, substeps, friction):
    """:func:`rk4_hold_vector` bit for bit, its vector operations compiled (:func:`_stage`).

    The state, the torque and the friction are copied into this thread's scratch array (as numpy
    converts them in the definition's expressions); the ABA calls read its argument views, and
    only the result becomes new arrays."""
    n = q.shape[0]
    stage, s, qa, va, ta, qs, vs, taus, frs = _buffers(n)
    aba = pin.aba
    qs[:] = q
    vs[:] = v
    b = _SLOTS * n
    s[b + _H] = h
    if friction is None:
        s[b + _WITH_FRICTION] = 0.0
    else:
        s[b + _WITH_FRICTION] = 1.0
        taus[:] = tau
        frs[:] = friction
        tau = ta
    stage(s, qs, 0)
    for _ in range(substeps):
        stage(s, aba(model, data, qa, va, tau), 1)
        stage(s, aba(model, data, qa, va, tau), 2)
        stage(s, aba(model, data, qa, va, tau), 3)
        stage(s, aba(model, data, qa, va, tau), 4)
    return qs.copy(), vs.copy()
