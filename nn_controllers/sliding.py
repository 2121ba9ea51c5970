"""Sliding surfaces, the reaching law and the slope-stepping schedule of Chapter 5 (numpy only).

Signs. Every error here is ``e = reference - plant``: ``e1 = y_d - y``,
``e2 = y'_d - y'``. With the joint subsystem (5.21) ``y'' = a^p + b^p u``
the error obeys ``e2' = y''_d - a^p - b^p u``, so a larger ``u`` makes ``e2``
fall, and every surface is a function that is positive when the plant lags
the reference.

* The sliding line (5.12): ``s = c e1 + e2``, ``c > 0``.
* The integral surface (5.11): ``s = e2 + 2 lambda e1 + lambda^2 int e1 dt``.
* The reaching law (5.6): ``s' = -p sgn(s)``, ``p >= 0``; with a boundary
  layer ``phi > 0`` (an option, off in the dissertation) ``sgn(s)`` becomes
  ``sat(s / phi)``.

The simplified system (5.13) is (5.9) with no disturbance, on the line:
``x1' = x2``, ``x2' = -p sgn(s) - c x2``, ``s = c x1 + x2`` (x = e); it moves
on the line ``x2 = -c x1`` once ``s = 0``, and the distance to the origin
decays as ``rho(t) = rho_0 exp(-c t)`` (5.16). :func:`simplified_flow` is its
closed-form solution (5.14) for a constant ``sgn(s)``, :func:`reaching_time`
and :func:`sliding_time` are (5.15) and (5.16), :func:`theorem_5_2` the
condition under which the steeper of two lines reaches the ``epsilon``
neighbourhood first.

The slope-stepping schedule (Sec. 5.3.2, (5.18)-(5.20)): slide on line ``c_1``
for ``dT``, then push with the largest gain ``p_max`` for ``dt`` under the old
line's law (which moves the state onto a steeper line through the origin), take
the slope of the point reached, ``c_i = -x2/x1`` (5.19), as the next line,
slide on it for ``dT``, and so on, ``k`` lines in all. With
``rho_{i,1} = rho_{i+1,0}`` (dt small), ``epsilon = rho_{1,0} exp(-dT sum c_i)``
gives ``dT = ln(rho_{1,0}/epsilon) / sum c_i`` (Steps 1-4), a fixed point in
``dT`` because the ``c_i`` depend on ``dT``; :func:`line_schedule` finds it by
bisection, which always terminates (the scan's plain iteration of Steps 1-4
need not converge). The sliding-time share (5.18) of ``k`` lines is
``k dT / (k dT + (k - 1) dt)``; :func:`choose_lines` takes the largest ``k``
whose share is still at least ``e`` (the intersection in Fig. 5.5: the total
time ``k dT + (k-1) dt`` falls with ``k``, Fig. 5.3, while the share falls too).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

SURFACES = ("line", "integral")


def switching(s: float, phi: float) -> float:
    """``sgn(s)`` of (5.6), or ``sat(s/phi)`` for a boundary layer ``phi > 0``; ``sgn(0) = 0``."""
    if phi > 0.0:
        r = s / phi
        return 1.0 if r > 1.0 else (-1.0 if r < -1.0 else r)
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


def line_surface(e1: float, e2: float, c: float) -> float:
    """(5.12) ``s = c e1 + e2``."""
    return c * e1 + e2


def integral_surface(e1: float, e2: float, integral: float, lam: float) -> float:
    """(5.11) ``s = e2 + 2 lambda e1 + lambda^2 int e1``."""
    return e2 + 2.0 * lam * e1 + lam * lam * integral


# -- the simplified system (5.13)-(5.17) -------------------------------------------------
def simplified_flow(x1: float, x2: float, c: float, p_sgn: float, t: float) -> tuple[float, float]:
    """(5.14): the state of ``x2' = -p sgn(s) - c x2`` after ``t`` from ``(x1, x2)``, ``p_sgn = p sgn(s)``
    held constant over ``t``."""
    e = math.exp(-c * t)
    x2t = x2 * e - (p_sgn / c) * (1.0 - e)
    x1t = x1 + (x2 / c) * (1.0 - e) - (p_sgn / c) * (t - (1.0 - e) / c)
    return x1t, x2t


def reaching_time(x1: float, x2: float, c: float, p: float) -> float:
    """(5.15) ``t_r = |c x1 + x2| / p``: the reaching law moves ``s`` at rate ``p``."""
    s = abs(c * x1 + x2)
    return 0.0 if s == 0.0 else (math.inf if p <= 0.0 else s / p)


def sliding_time(rho0: float, c: float, epsilon: float) -> float:
    """(5.16) ``t_s = ln(rho_0 / epsilon) / c``: on the line the distance decays as ``exp(-c t)``."""
    return max(0.0, math.log(rho0 / epsilon) / c)


def total_time_one_line(x1: float, x2: float, c: float, p: float, epsilon: float) -> float:
    """Reaching plus sliding time of one line from ``(x1, x2)`` (Theorem 5.2's ``t_r + t_s``).

    The reaching phase is the exact flow (5.14) to ``s = 0``; the sliding time is (5.16) from the
    point where the line is reached."""
    tr = reaching_time(x1, x2, c, p)
    s = c * x1 + x2
    sg = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
    y1, y2 = simplified_flow(x1, x2, c, p * sg, tr)
    return tr + sliding_time(math.hypot(y1, y2), c, epsilon)


def theorem_5_2(x10: float, rho0: float, c1: float, c2: float, p: float, epsilon: float) -> bool:
    """Theorem 5.2's condition (5.17) for ``c2 > c1``: the steeper line ends sooner if
    ``ln(rho_0 / epsilon) / (c1 c2) > |x10| / p``."""
    return math.log(rho0 / epsilon) / (c1 * c2) > abs(x10) / p


# -- the slope-stepping schedule (5.18)-(5.20) -------------------------------------------
def sliding_share(k: int, dT: float, dt: float) -> float:
    """(5.18): ``k dT / (k dT + (k - 1) dt)``."""
    total = k * dT + (k - 1) * dt
    return 1.0 if total <= 0.0 else k * dT / total


def share_dT(k: int, share: float, dt: float) -> float:
    """The smallest ``dT`` whose share (5.18) with ``k`` lines is ``share``:
    ``dT = e (k - 1) dt / (k (1 - e))`` (the superimposed curves of Fig. 5.5)."""
    return share * (k - 1) * dt / (k * (1.0 - share))


@dataclass(frozen=True)
class Schedule:
    """``k`` lines of slopes ``slopes`` (c_1 .. c_k), each slid for ``dT``, pushes of ``dt`` between."""

    slopes: tuple[float, ...]
    dT: float
    dt: float
    rho0: float
    epsilon: float
    iterations: int

    @property
    def k(self) -> int:
        return len(self.slopes)

    @property
    def total_time(self) -> float:
        """``T = k dT + (k - 1) dt`` (objective O 5.2)."""
        return self.k * self.dT + (self.k - 1) * self.dt

    @property
    def share(self) -> float:
        return sliding_share(self.k, self.dT, self.dt)


def push(x1: float, x2: float, c: float, p_max: float, dt: float, c_max: float) -> tuple[float, float, float]:
    """The push between two lines: ``p_max`` towards the origin under line ``c``'s law (5.13)
    for ``dt``, or until the point reached lies on the steepest allowed line ``c_max``, whichever
    comes first. Returns ``(x1, x2, duration)``.

    The push turns the state towards the origin: its slope ``-x2/x1`` grows without bound as
    ``x1`` nears zero, so a full ``dt`` from a small state would cross ``x1 = 0`` and overshoot.
    ``g(t) = c_max x1 + x2`` (``s`` of the ``c_max`` line) starts at ``(c_max - c) x1`` and
    falls (``g' = (c_max - c) x2 - p_max sgn(x1)``), so its zero, if before ``dt``, is found by
    bisection (60 halvings of ``[0, dt]``)."""
    sg = 1.0 if x1 > 0 else -1.0
    P = p_max * sg
    # g(t) = sg (c_max y1 + y2) with (y1, y2) = simplified_flow(x1, x2, c, P, t), written out with
    # the flow's operations in its order (the same bits; test_vsc.py holds it to the definition):
    # the line planning evaluates g about 12,000 times a run, and the call was most of its cost.
    x2c, Pc, nc = x2 / c, P / c, -c
    e = math.exp(nc * dt)
    f = 1.0 - e
    if sg * (c_max * (x1 + x2c * f - Pc * (dt - f / c)) + (x2 * e - Pc * f)) >= 0.0 or c >= c_max:
        if c >= c_max:
            return x1, x2, 0.0
        y1, y2 = simplified_flow(x1, x2, c, P, dt)
        return y1, y2, dt
    lo, hi = 0.0, dt
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        # Once lo and hi are neighbours, mid is one of them and the halvings left cannot move hi:
        # at mid == hi it stays whatever g(mid) says; at mid == lo a positive g repeats this step.
        if mid == hi:
            break
        e = math.exp(nc * mid)
        f = 1.0 - e
        if sg * (c_max * (x1 + x2c * f - Pc * (mid - f / c)) + (x2 * e - Pc * f)) > 0.0:
            if mid == lo:
                break
            lo = mid
        else:
            hi = mid
    y1, y2 = simplified_flow(x1, x2, c, P, hi)
    return y1, y2, hi


def next_slope(x1: float, x2: float, c: float, c_max: float) -> float:
    """(5.19) ``c_i = -x2/x1`` of the point a push reached, within ``[c_(i-1), c_max]``."""
    if x1 == 0.0:
        return c_max
    nxt = -x2 / x1
    return min(max(nxt, c), c_max) if math.isfinite(nxt) else c_max


def slopes_for(k: int, dT: float, rho0: float, c1: float, dt: float, p_max: float,
               c_max: float) -> tuple[tuple[float, ...], list[tuple[float, float]]]:
    """(5.19)-(5.20): the slopes ``c_1..c_k`` and the corner points, from ``rho0`` on line ``c1``
    (each push by :func:`push`)."""
    x1 = rho0 / math.sqrt(1.0 + c1 * c1)
    x2 = -c1 * x1
    slopes, corners = [c1], [(x1, x2)]
    c = c1
    for _ in range(1, k):
        e = math.exp(-c * dT)
        x1, x2 = x1 * e, x2 * e                  # slid dT on line c
        corners.append((x1, x2))
        x1, x2, _ = push(x1, x2, c, p_max, dt, c_max)
        corners.append((x1, x2))
        c = next_slope(x1, x2, c, c_max)
        slopes.append(c)
    e = math.exp(-c * dT)
    corners.append((x1 * e, x2 * e))
    return tuple(slopes), corners


def _slope_sum(k: int, dT: float, x1: float, x2: float, c1: float, dt: float, p_max: float,
               c_max: float) -> float:
    """``sum(slopes_for(k, dT, rho0, ...)[0])`` from slopes_for's start ``(x1, x2)`` on line ``c1``, the
    same bits (``sum`` adds left to right from 0, and ``0 + c_1`` is ``c_1``) without the corners."""
    total = c = c1
    for _ in range(1, k):
        e = math.exp(-c * dT)
        x1, x2, _ = push(x1 * e, x2 * e, c, p_max, dt, c_max)
        c = next_slope(x1, x2, c, c_max)
        total += c
    return total


TOL, MAX_ITERATIONS = 1e-9, 200     # line_schedule's bisection: relative bracket, halvings


def line_schedule(k: int, rho0: float, c1: float, dt: float, p_max: float, epsilon: float,
                  c_max: float = 20.0, tol: float = TOL, max_iterations: int = MAX_ITERATIONS) -> Schedule:
    """Steps 1-4 of Sec. 5.3.2 for ``k`` lines: the ``dT`` with ``dT = ln(rho0/eps) / sum c_i(dT)``.

    ``g(dT) = dT sum c_i(dT) - ln(rho0/eps)`` is negative at 0 and positive at
    ``ln(rho0/eps) / (k c1)`` (every ``c_i >= c1``), so bisection brackets a root and stops after at
    most ``max_iterations`` halvings (or when the bracket is below ``tol``)."""
    return _line_schedule(k, rho0, c1, dt, p_max, epsilon, c_max, tol, max_iterations)


# Rounding of the share (5.18) (a few units of 1e-16 on values <= 1) is far below this margin.
_SHARE_MARGIN = 1e-9


def _line_schedule(k, rho0, c1, dt, p_max, epsilon, c_max, tol, max_iterations, fails_below=None):
    """:func:`line_schedule`; given ``fails_below``, None as soon as the bracket shows that the
    schedule's share (5.18) will be below it.

    The share grows with dT and the bisection's result is at most its upper end ``hi``, so once
    ``sliding_share(k, hi, dt)`` is below ``fails_below`` by more than rounding, so is the result's:
    :func:`choose_lines` learns that ``k`` lines fail without finding their dT (the same answer,
    since a failing schedule is not returned). Used only where every slope is positive
    (``c_max >= c1``), where no later step of the search could raise instead."""
    if not (k >= 1 and rho0 > 0 and c1 > 0 and dt >= 0 and p_max > 0 and epsilon > 0):
        raise ValueError(f"line_schedule needs k >= 1, rho0, c1, p_max, epsilon > 0, dt >= 0; "
                         f"got k={k}, rho0={rho0}, c1={c1}, dt={dt}, p_max={p_max}, epsilon={epsilon}")
    target = math.log(rho0 / epsilon)
    if target <= 0.0:
        return Schedule((c1,) * 1, 0.0, dt, rho0, epsilon, 0)
    lo, hi = 0.0, target / (k * c1)
    if fails_below is not None:
        # The relative bound on the share's rounding needs a normal (k - 1) dt.
        if c_max >= c1 and (k - 1) * dt >= sys.float_info.min:
            fails_below -= _SHARE_MARGIN
            if sliding_share(k, hi, dt) < fails_below:
                return None
        else:
            fails_below = None
    x1 = rho0 / math.sqrt(1.0 + c1 * c1)     # slopes_for's start on line c_1, the same every call
    x2 = -c1 * x1
    it = 0
    while hi - lo > tol * max(1.0, hi) and it < max_iterations:
        mid = 0.5 * (lo + hi)
        if mid * _slope_sum(k, mid, x1, x2, c1, dt, p_max, c_max) < target:
            lo = mid
        else:
            hi = mid
            if fails_below is not None and sliding_share(k, hi, dt) < fails_below:
                return None
        it += 1
    slopes, _ = slopes_for(k, hi, rho0, c1, dt, p_max, c_max)
    return Schedule(slopes, hi, dt, rho0, epsilon, it)


def choose_lines(rho0: float, c1: float, dt: float, p_max: float, epsilon: float, share: float,
                 max_lines: int = 50, c_max: float = 20.0) -> Schedule:
    """The schedule with the most lines (least total time, O 5.2) whose share (5.18) is at least
    ``share`` (O 5.1); one line always qualifies (share 1).

    The qualifying k are 1 .. K: at a given dT the first k slopes do not depend on how many follow,
    so a longer schedule has a larger ``sum c_i`` and its fixed point dT(k) is no larger, while the
    dT a share needs, :func:`share_dT`, grows with k. The search therefore stops at the first k that
    fails (or at ``max_lines``); that k's search itself stops once its bracket fails
    (:func:`_line_schedule`)."""
    if not 0.0 < share < 1.0:
        raise ValueError(f"the sliding-time share e must be in (0, 1), got {share}")
    best = line_schedule(1, rho0, c1, dt, p_max, epsilon, c_max)
    for k in range(2, max_lines + 1):
        sch = _line_schedule(k, rho0, c1, dt, p_max, epsilon, c_max, TOL, MAX_ITERATIONS, share)
        if sch is None or sch.share < share:
            break
        best = sch
    return best


def simulate_schedule(schedule: Schedule, p_max: float, p_line: float, c_max: float,
                      period: float = 1e-3):
    """The simplified system (5.13) driven through ``schedule`` with a sampled reaching law
    (``p_line`` on the lines, ``p_max`` in the pushes), starting on line ``c_1`` at ``rho0``.
    Returns ``t, x1, x2, line index`` (for the phase-plane figures 5.4)."""
    c = schedule.slopes[0]
    x1 = schedule.rho0 / math.sqrt(1.0 + c * c)
    x2 = -c * x1
    t, out = 0.0, [(0.0, x1, x2, 0)]
    for i, ci in enumerate(schedule.slopes):
        if i > 0:   # the push (:func:`push`), drawn in steps of ``period``
            y1, y2, d = push(x1, x2, c, p_max, schedule.dt, c_max)
            steps = max(1, int(math.ceil(d / period)))
            for m in range(1, steps + 1):
                z1, z2 = simplified_flow(x1, x2, c, p_max * (1.0 if x1 > 0 else -1.0), d * m / steps)
                out.append((t + d * m / steps, z1, z2, i))
            x1, x2, t = y1, y2, t + d
        c = ci
        for _ in range(int(round(schedule.dT / period))):
            s = c * x1 + x2
            x1, x2 = simplified_flow(x1, x2, c, p_line * switching(s, 0.0), period)
            t += period
            out.append((t, x1, x2, i))
    a = np.array(out)
    return a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(int)


# -- reaching and sliding times of a sampled run (Definitions 5.1, 5.2) ---------------------
def reaching_sample(s: np.ndarray) -> int | None:
    """Definition 5.2 on samples: the first k at which ``s`` is zero or has changed sign from ``s[0]``
    (the trajectory has reached the manifold), or None."""
    s = np.asarray(s, dtype=float)
    if len(s) == 0:
        return None
    if s[0] == 0.0:
        return 0
    hit = np.flatnonzero(np.sign(s) != np.sign(s[0]))
    return int(hit[0]) if len(hit) else None


def sliding_samples(s: np.ndarray, band) -> np.ndarray:
    """Definition 5.1 on samples: True where the trajectory is on the manifold after reaching it,
    ``|s| <= band`` (a sampled reaching law holds s within about ``p T`` of zero, not at zero)."""
    s = np.asarray(s, dtype=float)
    on = np.abs(s) <= band
    k = reaching_sample(s)
    if k is None:
        return np.zeros(len(s), dtype=bool)
    on[:k] = False
    return on


def sign_changes_per_second(s: np.ndarray, period: float) -> float:
    """Chattering: sign changes of ``s`` per second (exact zeros do not count as a sign)."""
    s = np.asarray(s, dtype=float)
    sg = np.sign(s[np.isfinite(s)])
    sg = sg[sg != 0]
    if len(s) < 2:
        return 0.0
    return float(np.count_nonzero(sg[1:] != sg[:-1])) / ((len(s) - 1) * period)


def total_variation(u: np.ndarray) -> float:
    """Chattering of the command: ``sum |u(k+1) - u(k)|`` over the finite samples."""
    u = np.asarray(u, dtype=float)
    u = u[np.isfinite(u)]
    return float(np.abs(np.diff(u)).sum()) if len(u) > 1 else 0.0
