"""Reference motion primitives: each maps the local time of a segment to (y_d, y'_d, y''_d).

Every primitive starts at the previous segment's end position ``q0`` and is
evaluated on the sample instants that fall inside it, so a scenario is a
sequence of segments with no gaps. Each returns three arrays of shape (N, n).
The acceleration profile is what decides which effect a motion excites, so it
is stated for each primitive.
"""
from __future__ import annotations

import numpy as np

from .kinematics import forward_position, joint_motion


def _vec(value, n, what):
    arr = np.asarray(value, dtype=float)
    if arr.shape not in ((), (n,)):
        raise ValueError(f"{what} must be one number or {n} (one per joint), got {value!r}")
    arr = np.broadcast_to(arr, (n,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return arr


def hold(q0, tau, duration):
    """Stand still at ``q0``."""
    z = np.zeros((len(tau), len(q0)))
    return np.broadcast_to(q0, z.shape).copy(), z, z.copy()


def quintic(q0, tau, duration, to):
    """Minimum-jerk rest-to-rest move to ``to``: acceleration continuous, zero at both ends."""
    q1 = _vec(to, len(q0), "quintic 'to'")
    s = np.clip(tau / duration, 0.0, 1.0)[:, None]
    d = q1 - q0
    pos = q0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    acc = d * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    return pos, vel, acc


def quartic(q0, tau, duration, to):
    """Rest-to-rest move to ``to`` whose acceleration *jumps* at its start: ``p(u) = 6 u^2 - 8 u^3 +
    3 u^4``, u = t / D, so position and velocity are continuous with a segment that ends at rest,
    the acceleration jumps from 0 to ``12 (to - q0) / D^2`` and then falls smoothly to zero at the end
    (``p'' = 12 (1 - u)(1 - 3 u) / D^2``): one acceleration discontinuity, at the segment's start
    (the effective-inertia motion of Sec. 3.3.3)."""
    q1 = _vec(to, len(q0), "quartic 'to'")
    u = np.clip(tau / duration, 0.0, 1.0)[:, None]
    d = q1 - q0
    pos = q0 + d * (6 * u**2 - 8 * u**3 + 3 * u**4)
    vel = d * (12 * u - 24 * u**2 + 12 * u**3) / duration
    acc = d * (12 - 48 * u + 36 * u**2) / duration**2
    return pos, vel, acc


def parabolic(q0, tau, duration, to):
    """Bang-bang move to ``to``: constant acceleration +A then -A, A = 4 (to - q0) / D^2.

    Position is two parabolas; the acceleration jumps at the start, the middle
    and the end, which is what a high-speed point-to-point motion asks of the arm.
    """
    q1 = _vec(to, len(q0), "parabolic 'to'")
    accel = 4.0 * (q1 - q0) / duration**2
    t = np.clip(tau, 0.0, duration)[:, None]
    half = duration / 2
    first = t < half
    tr = duration - t
    pos = np.where(first, q0 + 0.5 * accel * t**2, q1 - 0.5 * accel * tr**2)
    vel = np.where(first, accel * t, accel * tr)
    acc = np.where(first, accel, -accel) * (tau < duration)[:, None]
    return pos, vel, acc


def cartesian_parabola(q0, tau, duration, end_cartesian, height):
    """The end effector on a parabola in the base frame, rest to rest (Sec. 3.3.2, Fig. 3.5.a: "the
    end effector is made to track a parabolic trajectory"), mapped into joints by the closed-form
    inverse kinematics (:func:`.kinematics.joint_motion`).

    From p0 = p(q0) to ``end_cartesian`` (m): ``p(s) = p0 + s (p1 - p0) + 4 h s (1 - s) e_z``, a
    parabola in the vertical plane through p0 and p1 whose vertex is ``height`` (m) above the chord
    at its middle, with the path parameter ``s(t) = 10 u^3 - 15 u^4 + 6 u^5``, u = t / D: the tool
    starts and stops at rest and its acceleration is continuous (zero at both ends), so the joint
    accelerations have no jumps (a smooth high-speed motion).
    """
    p0 = forward_position(q0)
    p1 = _vec(end_cartesian, 3, "cartesian_parabola 'end_cartesian'")
    h = float(height)
    if not np.isfinite(h):
        raise ValueError(f"cartesian_parabola 'height' must be finite, got {height!r}")
    u = np.clip(tau / duration, 0.0, 1.0)[:, None]
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    sdd = (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    ez = np.array([0.0, 0.0, 1.0])
    d = p1 - p0
    # p = p0 + s d + 4 h (s - s^2) e_z; dp/ds = d + 4 h (1 - 2 s) e_z; d2p/ds2 = -8 h e_z
    dp = d + 4 * h * (1 - 2 * s) * ez
    p = p0 + s * d + 4 * h * (s - s**2) * ez
    pd = dp * sd
    pdd = dp * sdd - 8 * h * ez * sd**2
    joint_motion(p0, np.zeros(3), np.zeros(3), branch=q0)   # the IK's configuration is the start's
    return joint_motion(p, pd, pdd)


def cosine(q0, tau, duration, amplitude, frequency):
    """Oscillation ``q0 + A (1 - cos(2 pi f t))`` per joint, starting from rest.

    The acceleration ``A (2 pi f)^2 cos(2 pi f t)`` changes sign every half
    period; with several joints at once it drives the coupling inertias.
    """
    n = len(q0)
    amp = _vec(amplitude, n, "cosine 'amplitude'")
    w = 2 * np.pi * _vec(frequency, n, "cosine 'frequency'")
    wt = w * tau[:, None]
    return q0 + amp * (1 - np.cos(wt)), amp * w * np.sin(wt), amp * w**2 * np.cos(wt)


def step(q0, tau, duration, to, at, natural_frequency):
    """A position step to ``to`` at local time ``at``, shaped by a critically damped
    second-order reference model of natural frequency ``wn`` (rad/s):
    ``y_d = q0 + (to - q0)(1 - (1 + wn s) exp(-wn s))``, ``s = t - at``.

    Velocity stays continuous; the acceleration jumps from 0 to ``(to - q0) wn^2``.
    """
    q1 = _vec(to, len(q0), "step 'to'")
    wn = float(natural_frequency)
    if not wn > 0:
        raise ValueError(f"step 'natural_frequency' must be positive, got {natural_frequency!r}")
    d = q1 - q0
    s = np.maximum(tau - at, 0.0)[:, None]
    e = np.exp(-wn * s)
    on = (tau >= at)[:, None]
    pos = q0 + d * (1 - (1 + wn * s) * e) * on
    vel = d * wn**2 * s * e * on
    acc = d * wn**2 * (1 - wn * s) * e * on
    return pos, vel, acc


def sines(q0, tau, duration, amplitude, angular_frequency):
    """A sum of sinusoids ``q0 + sum_j a_ij sin(w_j t)`` per joint i (Sec. 4.5, Fig. 4.18: the
    training reference made of sin(10t/3), sin(20t/3) and sin(10t)).

    ``angular_frequency``: the m frequencies w_j (rad/s); ``amplitude``: one row of m amplitudes for
    every joint, or one row per joint. The reference starts at ``q0`` with zero acceleration; its
    initial velocity ``sum_j a_ij w_j`` is zero when the amplitudes are chosen so (the bundled
    scenarios do: the arm starts at rest). The acceleration ``-sum_j a_ij w_j^2 sin(w_j t)`` is
    smooth and changes sign often.
    """
    n = len(q0)
    w = np.asarray(angular_frequency, dtype=float)
    if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)) or not np.all(w > 0):
        raise ValueError(f"sines 'angular_frequency' must be a list of positive finite rad/s, got {angular_frequency!r}")
    amp = np.asarray(amplitude, dtype=float)
    if amp.shape == w.shape:
        amp = np.broadcast_to(amp, (n, w.size))
    if amp.shape != (n, w.size) or not np.all(np.isfinite(amp)):
        raise ValueError(f"sines 'amplitude' must be {w.size} finite values (all joints) or {n} rows of "
                         f"{w.size} (one per joint), got {amplitude!r}")
    wt = np.asarray(tau, dtype=float)[:, None, None] * w            # (N, 1, m)
    s, c = np.sin(wt), np.cos(wt)
    pos = q0 + (amp * s).sum(axis=2)
    vel = (amp * w * c).sum(axis=2)
    acc = -(amp * w**2 * s).sum(axis=2)
    return pos, vel, acc


def learning_signal(q0, tau, duration, amplitude):
    """The learning signal that precedes a trajectory (Sec. 3.3): two raised-cosine
    bumps per joint, at one and two cycles over the preamble, weighted 1 and -1/4 so
    that the acceleration starts and ends at zero, summed, so every
    joint moves, the motion is rich enough to excite the estimators and the
    reference is back at rest at ``q0`` when the trajectory starts."""
    n = len(q0)
    amp = _vec(amplitude, n, "preamble 'amplitude'")
    pos = np.zeros((len(tau), n))
    vel = np.zeros_like(pos)
    acc = np.zeros_like(pos)
    for cycles, sign in ((1, 1.0), (2, -0.25)):
        w = 2 * np.pi * cycles / duration
        wt = w * np.clip(tau, 0.0, duration)[:, None]
        pos += sign * amp * 0.5 * (1 - np.cos(wt))
        vel += sign * amp * 0.5 * w * np.sin(wt)
        acc += sign * amp * 0.5 * w**2 * np.cos(wt)
    return q0 + pos, vel, acc


PRIMITIVES = {
    "hold": hold,
    "quintic": quintic,
    "quartic": quartic,
    "parabolic": parabolic,
    "cartesian_parabola": cartesian_parabola,
    "cosine": cosine,
    "step": step,
    "sines": sines,
}
