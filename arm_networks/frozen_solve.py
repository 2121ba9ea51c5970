"""The equilibrium solve of a dynamical network whose weights never change, compiled by numba.

The common case of the solve of (4.2)-(4.5) for a net nobody trains (NN_a and NN_b of the
adaptive sliding-mode law, Sec. 5.5.1; NN_phi and NN_psi of the dnn law, Sec. 4.5, until they
first learn): the input test, the fixed-point relaxation (4.4),
``g(u*)``, Gershgorin's test of ``-I + W D`` and the read-out, in one compiled call.
:meth:`.dynamical.DynamicalNetwork.frozen_solver` wraps it; everything this kernel does not
answer goes on to the net's general path there.

Every operation is that of the Python kernel :func:`.dynamical._solve_source` generates, in the
same order, so the same bits: each sum starts where the unrolled one starts and adds its terms
left to right; ``fastmath`` is off, so LLVM neither reorders a sum nor fuses a product into an
FMA; ``math.atan`` and ``math.tanh`` are the C library's, as in CPython. The tests hold it to
the Python kernel bit for bit and count the FMA instructions in its machine code.

The weights are an argument (one array, :func:`pack`), not constants compiled in, so one kernel
serves every net and numba can cache it on disk: a process loads it instead of compiling it
(docs/decisions.md, 2026-12-21).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from . import jit

# Where the scalars sit in the packed array after W (n x n), B (n x m) and c (n), and how many there are.
_WABS, _K, _S, _TOL, _CLIP, _SCALARS = range(6)
# mode's bits.
ATAN, STATE_OUTPUT = 1, 2

# The kernel's answers (its first return value).
WRONG_SHAPE, REFUSED, NOT_CONVERGED, STABLE, UNDECIDED = -1, 0, 1, 2, 3


def pack(W: tuple, B: tuple, c: tuple, k: float, s: float, tol: float, clip: float) -> np.ndarray:
    """The kernel's parameter array: ``W``, ``B`` and ``c`` row by row, then ``sum |w|`` (summed
    as :meth:`.dynamical.DynamicalNetwork._output` sums it: from 0, row by row), ``k``, ``s``,
    ``tol`` and the input clip."""
    scalars = [0.0] * _SCALARS
    scalars[_WABS] = sum(abs(w) for row in W for w in row)
    scalars[_K], scalars[_S], scalars[_TOL], scalars[_CLIP] = k, s, tol, clip
    p = np.array([w for row in W for w in row] + [b for row in B for b in row] + list(c) + scalars, dtype=np.float64)
    p.flags.writeable = False
    return p


def mode_of(sigmoid: str, output: str) -> int:
    """The kernel's ``mode`` for a net's sigmoid and read-out (:class:`.dynamical.DynamicalConfig`)."""
    return (ATAN if sigmoid == "atan" else 0) | (STATE_OUTPUT if output == "state" else 0)


def _solve(z, uin, P, mode, cap):
    """``(code, y, u, g, d, iterations)`` for input ``z`` (a tuple of m floats) from ``uin`` (n
    floats). ``code``: :data:`REFUSED` for an input outside the clip or not finite,
    :data:`NOT_CONVERGED` where the relaxation diverged or hit ``cap``, :data:`STABLE` where it
    converged and Gershgorin's discs (rows, then columns) put ``-I + W D(u*)`` in the left half
    plane, :data:`UNDECIDED` where it converged and the eigenvalues must decide, and
    :data:`WRONG_SHAPE` where ``z`` or ``uin`` do not fit the weights. ``u``, ``g = g(u*)`` and
    ``d = g'(u*)`` are tuples, ``uin`` where there is no answer."""
    n = len(uin)
    m = len(z)
    nw = n * n
    if P.shape[0] != nw + n * m + n + _SCALARS:
        return WRONG_SHAPE, math.nan, uin, uin, uin, 0
    base = nw + n * m + n
    wabs, k, s, tol, clip = P[base + _WABS], P[base + _K], P[base + _S], P[base + _TOL], P[base + _CLIP]
    atan = (mode & ATAN) != 0
    for j in range(m):
        if not (-clip <= z[j] <= clip):
            return REFUSED, math.nan, uin, uin, uin, 0
    # c = B z (each row's sum from its first product, as unrolled)
    c = np.empty(n)
    for i in range(n):
        row = nw + i * m
        acc = P[row] * z[0]
        for j in range(1, m):
            acc = acc + P[row + j] * z[j]
        c[i] = acc
    bound = wabs
    for i in range(n):
        bound = bound + abs(c[i])
    # Above twice the largest threshold tol (1 + sum|u|) can reach (every iterate is c + W g, |g| <= 1),
    # the step cannot pass the convergence test: its sum is skipped, as in the Python kernel.
    quick = 2.0 * tol * (1.0 + bound)
    u = np.empty(n)
    for i in range(n):
        u[i] = uin[i]
    g = np.empty(n)
    v = np.empty(n)
    converged = False
    it = 0
    for it in range(1, cap + 1):
        for i in range(n):
            g[i] = s * math.atan(k * u[i]) if atan else math.tanh(k * u[i])
        for i in range(n):
            acc = c[i]
            for j in range(n):
                acc = acc + P[i * n + j] * g[j]
            v[i] = acc
        step = abs(v[0] - u[0])
        for i in range(1, n):
            step = step + abs(v[i] - u[i])
        for i in range(n):
            u[i] = v[i]
        if quick < step < math.inf:
            continue
        if not step < math.inf:
            return NOT_CONVERGED, math.nan, uin, uin, uin, it
        scale = 1.0 + abs(u[0])
        for i in range(1, n):
            scale = scale + abs(u[i])
        if step <= tol * scale:
            converged = True
            break
    if not converged:
        return NOT_CONVERGED, math.nan, uin, uin, uin, cap
    ut, gt, dt = uin, uin, uin
    for i in range(n):
        x = k * u[i]
        if atan:
            t = s * math.atan(x)
            d = s * k / (1.0 + x * x)
        else:
            t = math.tanh(x)
            d = k * (1.0 - t * t)
        ut = tuple_setitem(ut, i, u[i])
        gt = tuple_setitem(gt, i, t)
        dt = tuple_setitem(dt, i, d)
    o = nw + n * m
    y = 0.0
    for i in range(n):
        y = y + P[o + i] * (u[i] if (mode & STATE_OUTPUT) != 0 else gt[i])
    # Gershgorin on W D (x_ab = w_ab d_b): each disc's centre x_cc plus its radius, the others of its row
    # (x_co), then of its column (x_oc), summed from 0; stable where every disc of either lies left of 1.
    stable = False
    for columns in range(2):
        stable = True
        for c in range(n):
            radius = 0.0
            for o in range(n):
                if o != c:
                    a, b = (o, c) if columns else (c, o)
                    radius = radius + abs(P[a * n + b] * dt[b])
            centre = P[c * n + c] * dt[c]
            if not (centre + radius if n > 1 else centre) < 1.0:
                stable = False
                break
        if stable:
            break
    return (STABLE if stable else UNDECIDED), y, ut, gt, dt, it


def tuple_setitem(t, i, value):
    """``t`` with item ``i`` replaced (plain Python; :func:`kernel` compiles numba's own)."""
    return t[:i] + (value,) + t[i + 1:]


def compile_kernel(cache: bool = True):
    """:func:`_solve` compiled by numba (:func:`.jit.compiled`: on disk with
    ``cache``, else in memory, where its machine code can be inspected), with numba's own
    ``tuple_setitem``."""
    from numba.cpython.unsafe.tuple import tuple_setitem as compiled_setitem

    py = type(_solve)(_solve.__code__, dict(globals(), tuple_setitem=compiled_setitem), _solve.__name__)
    return jit.compiled(py, cache)


@lru_cache(maxsize=None)
def kernel():
    """The compiled :func:`_solve`, cached on disk (:func:`compile_kernel`), one per process."""
    return compile_kernel(cache=True)


@lru_cache(maxsize=None)
def entry(m: int, n: int):
    """:func:`kernel`'s machine code for a net of ``m`` inputs and ``n`` nodes, called without numba's
    dispatch: ``entry(m, n)(z, uin, P, mode, cap)``.

    The dispatcher types every argument of every call, which for a net's input tuple is half of a
    solve's cost. The entry point (numba's ``Dispatcher.get_overload``) only unboxes: it takes a
    tuple of ``m`` and one of ``n`` numbers (each as ``float()`` takes it, ints and numpy scalars
    included), a one-dimensional float64 array and two ints, and raises TypeError for anything
    else (ValueError for a tuple longer than its type). The kernel is compiled, or loaded from the
    cache, by calling it once on arguments of these types."""
    args = ((0.0,) * m, (0.0,) * n, pack(((0.0,) * n,) * n, ((0.0,) * m,) * n, (0.0,) * n, 1.0, 1.0, 1e-10, 1.0), 0, 1)
    return jit.entry_point(kernel(), args)
