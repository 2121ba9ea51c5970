"""Identification model (4.12)-(4.16) and indirect control law (4.20) of Sec. 4.3-4.4, pure numpy.

The model. A plant of relative degree one is modelled as::

    y(k+1) = phi(Y_k, U_k) + psi(Y_k, U_k) u(k)                  (4.12), (4.13)

with phi and psi two networks, NN_phi and NN_psi (:class:`DynamicalLearner`
around a :class:`~.dynamical.DynamicalNetwork`, :class:`StaticLearner` around
the MLP of Chapter 3 with back-propagation, or :class:`FixedLearner` for a
known constant, Example 4.1's ``psi = 1``). Each net sees delayed samples
chosen by a :class:`Regressor`: for every derivative order i of the output
(only y for a discrete plant (4.12); y, y', ... for the continuous form
(4.15)-(4.16)) the samples ``y^(i)(k) .. y^(i)(k - m_i)``, then the past inputs
``u(k-1) .. u(k - m_u)``.

Delay convention. (4.21) and Table 4.1 write ``U = [u(k-1) .. u(k - m3)]``, so
``m3 = 0`` means no input sample; Sec. 4.3.1 writes ``u(k-1-m3)``, one sample
for ``m3 = 0``, which would give Example 4.1's NN_phi three inputs where its
``B(0) = I`` is 2 x 2. The (4.21) convention is used throughout: ``m`` past
inputs for ``m_u = m``, ``m + 1`` output samples for ``m_i = m``
(``m_i = -1``: that order is not an input). :func:`table41_regressors` maps a
row ``(m1, .., m6)`` of Table 4.1 to the two regressors: NN_phi gets
``(y: m1, y': m2, u: m3)``, NN_psi ``(y: m4, y': m5, u: m6)``.

Learning (series-parallel: the regressors hold measured outputs). At sample
k+1, ``e(k+1) = y(k+1) - y^(k+1)`` with ``y^(k+1) = phi^(k) + psi^(k) u(k)``
the prediction made at k; NN_phi learns from ``e``, NN_psi from ``u(k) e``
(the scan's ``u(k-1) e(k)``, one sample later), both at the equilibria /
activations of their evaluation at k, which is the gradient of ``1/2 e^2``.

Control (4.20)::

    u(k) = [y_d(k+1) - phi^] / psi^

with ``|psi^|`` held at a floor of the known sign (``psi_sign psi^ >=
psi_min``, as MRAC's ``b0_min``): below it the floor is used and
``floor_hits`` counts it. Learning during control is optional
(``observe(..., learn=False)``). ``u_limit`` (default none) clips the command
and ``u_clips`` counts it.

``psi_scale`` (default 1): ``psi^ = psi_scale NN_psi``. For a sampled
continuous plant (4.16) of relative degree two, ``y(k+1)`` depends on ``u(k)``
through about ``g T^2 / 2``; with ``psi_scale = T^2 / 2`` the net learns the
order-one ``g`` instead of a number of order 1e-5 (docs/decisions.md).

Per sample k, in this order::

    e = model.observe(y_k)          # learns from e(k) if a prediction exists (and learn=True)
    phi, psi = model.evaluate()      # the nets at the regressors of k
    u = model.control(y_d_next)      # or model.apply(u) for a given input (identification)

:func:`identify` runs passes over a recorded data set and returns the
learning curve.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .dynamical import DynamicalNetwork, LmsConfig, lms_update
from .mlp import Mlp
from .training import BackpropTrainer


@dataclass(frozen=True)
class Regressor:
    """Delays of one net's input: ``y`` one count per derivative order (-1: unused), ``u`` past inputs."""

    y: tuple[int, ...]
    u: int = 0

    def __post_init__(self):
        y = tuple(int(m) for m in self.y)
        if not y or any(m < -1 for m in y) or int(self.u) != self.u or self.u < 0:
            raise ValueError(f"delays must be >= -1 per output order and u >= 0, got y={self.y!r}, u={self.u!r}")
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "u", int(self.u))
        if self.n_inputs == 0:
            raise ValueError("a regressor needs at least one input")

    @property
    def n_inputs(self) -> int:
        return sum(m + 1 for m in self.y) + self.u

    @property
    def orders(self) -> int:
        return len(self.y)


def table41_regressors(m1: int, m2: int, m3: int, m4: int, m5: int, m6: int) -> tuple[Regressor, Regressor]:
    """Table 4.1 / (4.21): NN_phi on ``y (m1), y' (m2), u (m3)``; NN_psi on ``y (m4), y' (m5), u (m6)``."""
    return Regressor((m1, m2), m3), Regressor((m4, m5), m6)


# -- the nets behind phi and psi ------------------------------------------------------------
class FixedLearner:
    """A known constant (Example 4.1's ``psi = 1``): evaluates to ``value``, learns nothing."""

    def __init__(self, value: float, n_inputs: int = 1):
        self.value = float(value)
        self.n_inputs = n_inputs

    def evaluate(self, z) -> float:
        return self.value

    def learn(self, e: float) -> None:
        pass


class DynamicalLearner:
    """A dynamical network (Sec. 4.2) with its relaxation state and LMS step sizes."""

    def __init__(self, net: DynamicalNetwork, lms: LmsConfig, u0=None):
        self.net = net
        self.lms = lms
        self.eq = net.equilibrium(u0)
        self.n_inputs = net.config.n_inputs

    def evaluate(self, z) -> float:
        return self.net.output(z, self.eq)

    def learn(self, e: float) -> None:
        lms_update(self.net, self.eq, e, self.lms)


class StaticLearner:
    """The static MLP of Chapter 3 trained by on-line back-propagation (3.23), step ``lr``."""

    def __init__(self, net: Mlp, lr: float):
        if net.config.n_outputs != 1:
            raise ValueError("phi and psi nets have one output")
        self.trainer = BackpropTrainer(net, lr=lr, order="cyclic")
        self.n_inputs = net.config.n_inputs
        self._z = None
        self._y = 0.0

    @property
    def net(self) -> Mlp:
        return self.trainer.net

    def evaluate(self, z) -> float:
        self._z = np.array(z, dtype=float)
        self._y = float(self.trainer.predict(self._z)[0])
        return self._y

    def learn(self, e: float) -> None:
        # (3.23) on the target y + e: its a-priori error is e, at the weights of the evaluation.
        if self._z is not None and math.isfinite(e):
            self.trainer.step(self._z, [self._y + e])


# -- the model ------------------------------------------------------------------------------
class IdentificationModel:
    """``y(k+1) = phi^ + psi^ u(k)`` (4.13) with its regressor history, learning and control law (4.20)."""

    def __init__(self, phi_regressor: Regressor, psi_regressor: Regressor, phi, psi,
                 psi_min: float = 1e-3, psi_sign: float = 1.0, u_limit: float = math.inf,
                 psi_scale: float = 1.0):
        if phi_regressor.orders != psi_regressor.orders:
            raise ValueError("phi and psi regressors must cover the same output derivatives")
        for name, reg, net in (("phi", phi_regressor, phi), ("psi", psi_regressor, psi)):
            if not isinstance(net, FixedLearner) and net.n_inputs != reg.n_inputs:
                raise ValueError(f"NN_{name} has {net.n_inputs} inputs, its delays {reg} give {reg.n_inputs}")
        if not (math.isfinite(psi_min) and psi_min > 0):
            raise ValueError(f"psi_min must be positive, got {psi_min!r}")
        if psi_sign not in (1.0, -1.0, 1, -1):
            raise ValueError(f"psi_sign must be +1 or -1, got {psi_sign!r}")
        if not u_limit > 0:
            raise ValueError(f"u_limit must be positive, got {u_limit!r}")
        if not (math.isfinite(psi_scale) and psi_scale > 0):
            raise ValueError(f"psi_scale must be positive and finite, got {psi_scale!r}")
        self.psi_scale = float(psi_scale)
        self.phi_regressor, self.psi_regressor = phi_regressor, psi_regressor
        self.phi, self.psi = phi, psi
        self.psi_min, self.psi_sign, self.u_limit = float(psi_min), float(psi_sign), float(u_limit)
        self.orders = phi_regressor.orders
        self._ny = [max(a, b) + 1 for a, b in zip(phi_regressor.y, psi_regressor.y)]
        self._nu = max(phi_regressor.u, psi_regressor.u, 1)
        self.floor_hits = 0
        self.u_clips = 0
        self.reset([0.0] * self.orders)

    @property
    def warmup(self) -> int:
        """Samples of history the regressors reach back (the first prediction needs them)."""
        return max(max(self._ny) - 1, self._nu)

    def reset(self, y_now: Sequence[float], y_past: Sequence[Sequence[float]] = (),
              u_past: Sequence[float] = ()) -> None:
        """Start at sample k with ``y_now`` (one value per derivative order).

        ``y_past`` (oldest first) and ``u_past`` (oldest first, up to u(k-1))
        fill the history; what they do not cover repeats the oldest output
        sample given and zero input. No prediction is pending after a reset.
        """
        y_now = [float(v) for v in y_now]
        if len(y_now) != self.orders:
            raise ValueError(f"expected {self.orders} output samples (y and derivatives), got {len(y_now)}")
        samples = [list(map(float, s)) for s in y_past] + [y_now]
        self._y = [deque(maxlen=n) for n in self._ny]      # newest first
        for i, d in enumerate(self._y):
            for s in samples:
                d.appendleft(s[i])
            while len(d) < d.maxlen:
                d.append(d[-1])
        self._u = deque(maxlen=self._nu)                     # u(k-1) first
        for u in u_past:
            self._u.appendleft(float(u))
        while len(self._u) < self._nu:
            self._u.append(0.0)
        self._pending = None      # (y^(k+1), u(k)) of the last prediction
        self.phi_value = self.psi_value = math.nan

    def _z(self, reg: Regressor) -> list[float]:
        z = []
        for m, d in zip(reg.y, self._y):
            z.extend(list(d)[:m + 1])
        z.extend(list(self._u)[:reg.u])
        return z

    def regressors(self) -> tuple[list[float], list[float]]:
        """The inputs of NN_phi and NN_psi at the current sample."""
        return self._z(self.phi_regressor), self._z(self.psi_regressor)

    def observe(self, y_now: Sequence[float], learn: bool = True) -> float:
        """Sample k+1 arrives: shift the history, learn from ``e = y - y^`` (if predicted); returns e (or nan)."""
        y_now = [float(v) for v in y_now]
        if len(y_now) != self.orders:
            raise ValueError(f"expected {self.orders} output samples (y and derivatives), got {len(y_now)}")
        for d, v in zip(self._y, y_now):
            d.appendleft(v)
        if self._pending is None:
            return math.nan
        y_hat, u = self._pending
        self._pending = None
        e = y_now[0] - y_hat
        if learn and math.isfinite(e):
            self.phi.learn(e)                   # NN_phi from e
            self.psi.learn(self.psi_scale * u * e)   # NN_psi from u e (4.13), d e / d NN_psi = psi_scale u
        return e

    def evaluate(self) -> tuple[float, float]:
        """phi^ and psi^ at the current sample's regressors."""
        z_phi, z_psi = self.regressors()
        self.phi_value = self.phi.evaluate(z_phi)
        self.psi_value = self.psi_scale * self.psi.evaluate(z_psi)
        return self.phi_value, self.psi_value

    def apply(self, u: float) -> float:
        """Record the input u(k) applied at this sample; returns the prediction y^(k+1) (4.13)."""
        u = float(u)
        y_hat = self.phi_value + self.psi_value * u
        self._pending = (y_hat, u)
        self._u.appendleft(u)
        return y_hat

    def control(self, y_d_next: float) -> float:
        """(4.20): ``u = (y_d(k+1) - phi^) / psi^`` with the floor on ``|psi^|``; applies and returns it."""
        psi = self.psi_value
        if not (self.psi_sign * psi >= self.psi_min):      # NaN-safe: a NaN psi is held at the floor too
            psi = self.psi_sign * self.psi_min
            self.floor_hits += 1
        u = (float(y_d_next) - self.phi_value) / psi
        if not math.isfinite(u):
            u = 0.0 if math.isnan(u) else math.copysign(self.u_limit if math.isfinite(self.u_limit) else 0.0, u)
            self.u_clips += 1
        elif abs(u) > self.u_limit:
            u = math.copysign(self.u_limit, u)
            self.u_clips += 1
        self.apply(u)
        return u


def identify(model: IdentificationModel, Y, U, passes: int, eval_each_pass: bool = True) -> np.ndarray:
    """Series-parallel identification on a record: ``Y`` (K, orders) output samples, ``U`` (K,) inputs.

    Each pass resets the history to the record's start (the first
    ``model.warmup`` samples fill it) and learns sample by sample. Returns the
    learning curve: ``curve[0]`` the one-step prediction MSE before training,
    ``curve[p]`` after pass p, each measured by a pass with learning off
    (``eval_each_pass``), or else the MSE of the a-priori errors during pass p.
    """
    Y = np.asarray(Y, dtype=float)
    Y = Y[:, None] if Y.ndim == 1 else Y
    U = np.asarray(U, dtype=float).reshape(-1)
    if Y.shape[0] != U.shape[0] or Y.shape[1] != model.orders:
        raise ValueError(f"Y must be (K, {model.orders}) and U (K,), got {Y.shape} and {U.shape}")
    if not (np.all(np.isfinite(Y)) and np.all(np.isfinite(U))):
        raise ValueError("identification data must be finite")
    k0 = model.warmup
    Yl, Ul = Y.tolist(), U.tolist()

    def one_pass(learn: bool) -> float:
        model.reset(Yl[k0], Yl[:k0], Ul[:k0])
        sq = 0.0
        for k in range(k0, len(Ul) - 1):
            model.evaluate()
            model.apply(Ul[k])
            e = model.observe(Yl[k + 1], learn=learn)
            sq += e * e
        return sq / max(1, len(Ul) - 1 - k0)

    def frozen() -> float:
        states = _save(model)
        mse = one_pass(False)
        _restore(model, states)
        return mse

    curve = [frozen()]
    for _ in range(int(passes)):
        during = one_pass(True)
        curve.append(frozen() if eval_each_pass else during)
    return np.array(curve)


def _save(model):
    return [l.eq.copy() if isinstance(l, DynamicalLearner) else None for l in (model.phi, model.psi)]


def _restore(model, states):
    for l, s in zip((model.phi, model.psi), states):
        if s is not None:
            l.eq = s


def parameters(learner) -> np.ndarray:
    """All weights of a learner as one vector (for the weight-settling measure of Example 4.4)."""
    if isinstance(learner, DynamicalLearner):
        n = learner.net
        return np.concatenate([n.c, n.W.ravel(), n.B.ravel()])
    if isinstance(learner, StaticLearner):
        return learner.net.flat_params()
    return np.zeros(0)
