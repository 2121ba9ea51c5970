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

from dataclasses import dataclass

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
    """

    def __init__(self, n_joints: int):
        self.position = np.zeros((3, n_joints))
        self.velocity = np.zeros((2, n_joints))
        self.empty = True

    def push(self, position, velocity) -> None:
        if self.empty:
            self.position[:] = position
            self.velocity[:] = velocity
            self.empty = False
            return
        self.position = np.roll(self.position, 1, axis=0)
        self.velocity = np.roll(self.velocity, 1, axis=0)
        self.position[0], self.velocity[0] = position, velocity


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


def regressor(variant: int, joint: int, history: History, u: float = 0.0) -> np.ndarray:
    """``phi_i(k)`` of model ``variant`` for joint ``joint`` at the newest sample of ``history``.

    ``u`` fills the input slot; the controller leaves it 0 while computing u(k)
    and writes the applied effort into it once it is known.
    """
    i = joint
    v = history.velocity
    if variant == 1:
        # Columns j, rows k, k-1, k-2: c_j0 y_j(k) + c_j1 y_j(k-1) + c_j2 y_j(k-2).
        return np.concatenate(([u, v[0, i]], history.position.T.ravel()))
    if variant == 2:
        return np.array([u, v[0, i], 1.0])
    if variant == 3:
        others = [j for j in range(v.shape[1]) if j != i]
        return np.concatenate(([u, v[0, i]], v[:, others].T.ravel(), [1.0]))
    raise ValueError(f"variant must be 1, 2 or 3 (the subsystem models of Sec. 3.2), got {variant!r}")
