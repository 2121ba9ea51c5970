"""Closed-form kinematics of the Stanford arm's first three joints (DH frames 0-3).

The tool point is the origin of DH frame 3, the tip of the boom:
``p = (c1 s2 q3 - s1 d2,  s1 s2 q3 + c1 d2,  d1 + c2 q3)``.
The test suite checks this against Pinocchio's forward kinematics.
"""
from __future__ import annotations

import numpy as np

from .dh import STANFORD_DH

D1 = STANFORD_DH[0].d
D2 = STANFORD_DH[1].d


def forward_position(q) -> np.ndarray:
    """Tool position (m) for joint vectors ``q`` of shape (3,) or (N, 3)."""
    q = np.asarray(q, dtype=float)
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    return np.stack([c1 * s2 * q3 - s1 * D2, s1 * s2 * q3 + c1 * D2, D1 + c2 * q3], axis=-1)


class UnreachableError(ValueError):
    """A Cartesian goal that no joint vector within the limits reaches."""


def inverse_position(p) -> np.ndarray:
    """Joint vector (q1, q2, q3) that puts the tool at ``p`` (base frame, m).

    Of the two arm configurations the one with ``q2`` in [0, pi] (boom in front
    of the shoulder offset) is returned, or the mirrored one (``q2`` < 0) when
    only that one is within the joint limits. Raises :class:`UnreachableError`
    with the reason when ``p`` is closer to the z axis than the shoulder offset
    d2 or needs a boom stroke or angle outside the joint limits.
    """
    x, y, z = (float(c) for c in p)
    r2 = x * x + y * y - D2 * D2
    if r2 < 0:
        raise UnreachableError(
            f"point {tuple(p)} is {np.sqrt(x * x + y * y):.4f} m from the base z axis, "
            f"inside the shoulder offset d2 = {D2} m")
    rho = np.sqrt(r2)
    h = z - D1
    q3 = float(np.hypot(rho, h))
    reasons = []
    for sign in (1.0, -1.0):  # boom in front of the shoulder offset first, then the mirrored arm
        q2 = sign * float(np.arctan2(rho, h))
        q1 = float(np.arctan2(y, x) - np.arctan2(D2, sign * rho))
        q1 = float((q1 + np.pi) % (2 * np.pi) - np.pi)
        q = np.array([q1, q2, q3])
        bad = [(value, link) for value, link in zip(q, STANFORD_DH[:3]) if not link.lower <= value <= link.upper]
        if not bad:
            return q
        reasons.append(", ".join(f"{link.name} = {value:.4f}, outside [{link.lower:.4f}, {link.upper:.4f}]"
                                 for value, link in bad))
    detail = reasons[0] if reasons[0] == reasons[1] else f"{reasons[0]} (mirrored arm: {reasons[1]})"
    raise UnreachableError(f"point {tuple(float(c) for c in p)} needs {detail}")


def jacobian(q) -> np.ndarray:
    """dp/dq of :func:`forward_position` at one joint vector ``q`` (3 x 3)."""
    q1, q2, q3 = (float(x) for x in q)
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    return np.array([[-s1 * s2 * q3 - c1 * D2, c1 * c2 * q3, c1 * s2],
                     [c1 * s2 * q3 - s1 * D2, s1 * c2 * q3, s1 * s2],
                     [0.0, -s2 * q3, c2]])


def joint_motion(p, pd, pdd, branch=None):
    """Joint position, velocity and acceleration that move the tool along the Cartesian
    samples ``p, pd, pdd`` (each N x 3, base frame): ``q = IK(p)``, ``q' = J^-1 p'``,
    ``q'' = J^-1 (p'' - J' q')`` (J' q' as the derivative of J along q', by central
    differences: its error is O(1e-10) here, far below the sampled motion's).

    ``branch``: a joint vector the first sample must equal (the segment's start); a
    UnreachableError if the inverse kinematics picks another configuration there.
    """
    p, pd, pdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (p, pd, pdd))
    q = np.array([inverse_position(x) for x in p]).reshape(len(p), 3)
    if branch is not None and len(q) and not np.allclose(q[0], branch, atol=1e-9):
        raise UnreachableError(f"the path starts at joints {np.round(q[0], 6).tolist()}, not at the segment's "
                               f"start {np.round(np.asarray(branch, dtype=float), 6).tolist()}")
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    h = 1e-6
    for k in range(len(q)):
        jac = jacobian(q[k])
        if abs(np.linalg.det(jac)) < 1e-9:
            raise UnreachableError(f"the path passes a singular pose at joints {np.round(q[k], 6).tolist()}")
        qd[k] = np.linalg.solve(jac, pd[k])
        jdot_qd = (jacobian(q[k] + h * qd[k]) - jacobian(q[k] - h * qd[k])) @ qd[k] / (2 * h)
        qdd[k] = np.linalg.solve(jac, pdd[k] - jdot_qd)
    return q, qd, qdd
