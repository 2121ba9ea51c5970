"""The three linearized subsystem models of Sec. 3.2 as regressors (2.35, 3.2-3.5).

Each model of joint i is linear in its parameters,
``y'_i(k+1) = theta_i^T phi_i(k)``, with ``theta_i = [b_0, a_1, ...]`` and
``phi_i(k) = [u_i(k), y'_i(k), ...]`` (the order of (3.10): input first, then
the joint's own velocity, then the coupling terms and the constant):

* Model 1 (3.2), 11 parameters: coupling as moving averages of the positions of
  all three joints, ``sum_j (c_j0 y_j(k) + c_j1 y_j(k-1) + c_j2 y_j(k-2))``;
  no constant (gravity is a function of the positions it already contains).
* Model 2 (3.3), 3 parameters: everything else lumped into one constant V_i.
* Model 3 (3.4), 7 parameters: the other two joints' velocities at k and k-1,
  gravity lumped into V_i.

Models are numbered as the controls built on them ("control 1/2/3").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from operator import itemgetter
from typing import Callable

import numpy as np

B0, A1 = 0, 1  # indices of b_0 and a_1, the same in every model


@dataclass(frozen=True)
class SubsystemModel:
    """Parameter names of one model and where its constant V_i is (None: no constant)."""

    variant: int
    names: tuple[str, ...]
    constant: int | None

    @property
    def size(self) -> int:
        return len(self.names)


class History:
    """The last samples of every joint's position (k .. k-2) and velocity (k, k-1).

    Row 0 is sample k. Before the first sample is pushed the rows are zero; the
    first :meth:`push` fills every row with that sample, i.e. the arm is taken
    to have been at rest there, which is what the regressors need at k = 0.

    The samples are kept in one tuple of floats, :attr:`flat`:
    ``q(k), q(k-1), q(k-2), y'(k), y'(k-1)`` (n entries each), then the
    constants 0 and 1; every :func:`regressor_getter` picks its entries from it.
    ``position`` (3 x n) and ``velocity`` (2 x n) are arrays built from it on
    access (copies: writing into one does not change the history).

    With a ``bound``, :attr:`clean` counts the latest pushes (the first counts
    as 3: it fills three rows) whose positions and velocities were all finite
    and below ``bound`` in magnitude, up to 4: ``clean >= 3`` means all of
    :attr:`flat`, ``clean == 4`` also what it held before the last push.
    """

    def __init__(self, n_joints: int, bound: float | None = None):
        n = self.n_joints = int(n_joints)
        self.flat = (0.0,) * (5 * n) + _CONSTANTS
        self.empty = True
        self.bound = bound
        self.clean = 0
        # q(k) + y'(k) + the old flat -> the new flat: q(k), old q(k), old q(k-1), y'(k), old y'(k), 0, 1.
        old = 2 * n
        self._shift = itemgetter(*range(n), *range(old, old + 2 * n), *range(n, 2 * n),
                                 *range(old + 3 * n, old + 4 * n), old + 5 * n, old + 5 * n + 1)

    @property
    def position(self) -> np.ndarray:
        n = self.n_joints
        return np.array(self.flat[:3 * n]).reshape(3, n)

    @property
    def velocity(self) -> np.ndarray:
        n = self.n_joints
        return np.array(self.flat[3 * n:5 * n]).reshape(2, n)

    def _floats(self, x) -> list:
        """``x`` as a list of n floats, converted as when assigned to a row of a float array."""
        row = np.empty(self.n_joints)
        row[...] = x
        return row.tolist()

    def push(self, position, velocity) -> None:
        # The sim's observations are float64 arrays: tolist() gives their values as floats.
        n = self.n_joints
        try:
            q, v = position.tolist(), velocity.tolist()
        except AttributeError:
            q = v = None
        if q is None or len(q) != n or len(v) != n or type(q[0]) is not float or type(v[0]) is not float:
            q, v = self._floats(position), self._floats(velocity)
        # hypot does not overflow, and a nan or inf makes it nan or inf, which fail the test.
        ok = self.bound is not None and math.hypot(*q, *v) < self.bound
        if self.empty:
            self.flat = tuple(q * 3 + v * 2) + _CONSTANTS
            self.empty = False
            self.clean = 3 if ok else 0
        else:
            self.flat = self._shift((*q, *v, *self.flat))
            clean = self.clean
            self.clean = (clean + 1 if clean < 4 else 4) if ok else 0


_CONSTANTS = (0.0, 1.0)


def _model_1(n_joints: int) -> SubsystemModel:
    names = ["b0", "a1"] + [f"c{j + 1}{m}" for j in range(n_joints) for m in range(3)]
    return SubsystemModel(1, tuple(names), None)


def _model_3(n_joints: int, joint: int) -> SubsystemModel:
    others = [j for j in range(n_joints) if j != joint]
    names = ["b0", "a1"] + [f"c{j + 1}{m}" for j in others for m in range(2)] + ["V"]
    return SubsystemModel(3, tuple(names), len(names) - 1)


def subsystem_model(variant: int, joint: int, n_joints: int = 3) -> SubsystemModel:
    """The parameter layout of model ``variant`` (1, 2 or 3) for joint index ``joint``."""
    if variant == 1:
        return _model_1(n_joints)
    if variant == 2:
        return SubsystemModel(2, ("b0", "a1", "V"), 2)
    if variant == 3:
        return _model_3(n_joints, joint)
    raise ValueError(f"variant must be 1, 2 or 3 (the subsystem models of Sec. 3.2), got {variant!r}")


@lru_cache(maxsize=None)
def regressor_getter(variant: int, joint: int, n_joints: int = 3) -> Callable[[tuple], tuple]:
    """A function of :attr:`History.flat` that returns ``phi_i(k)`` of model ``variant`` for joint
    ``joint`` as a tuple, with 0 in the input slot: the entries picked by one ``itemgetter``."""
    n = n_joints
    q0, q1, q2, v0, v1, zero, one = 0, n, 2 * n, 3 * n, 4 * n, 5 * n, 5 * n + 1
    if variant == 1:
        # Columns j, rows k, k-1, k-2: c_j0 y_j(k) + c_j1 y_j(k-1) + c_j2 y_j(k-2).
        index = [zero, v0 + joint] + [r + j for j in range(n) for r in (q0, q1, q2)]
    elif variant == 2:
        index = [zero, v0 + joint, one]
    elif variant == 3:
        index = [zero, v0 + joint] + [r + j for j in range(n) if j != joint for r in (v0, v1)] + [one]
    else:
        raise ValueError(f"variant must be 1, 2 or 3 (the subsystem models of Sec. 3.2), got {variant!r}")
    return itemgetter(*index)


def regressor(variant: int, joint: int, history: History, u: float = 0.0) -> np.ndarray:
    """``phi_i(k)`` of model ``variant`` for joint ``joint`` at the newest sample of ``history``.

    ``u`` fills the input slot; the controller leaves it 0 while computing u(k)
    and writes the applied effort into it once it is known.
    """
    phi = np.array(regressor_getter(variant, joint, history.n_joints)(history.flat))
    phi[0] = u
    return phi
