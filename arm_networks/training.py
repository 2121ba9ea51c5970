"""On-line training of the MLP: per-neuron RLS (3.34)-(3.36) and back-propagation (3.23)-(3.33).

Both algorithms are sample by sample (on-line, Step 5 of Sec. 3.5.2: "a sample
from a cyclic training pattern"), over epochs; each epoch presents every
training sample once, in an order that is either a fresh permutation drawn
from ``seed`` (``order="shuffle"``, the default: the same seed gives both
algorithms the same sequence) or the stored order (``order="cyclic"``). For
each sample the forward pass and all the back-propagated errors are computed
with the weights of before the sample; then every layer is updated.

Errors (readings of the scan). With ``E = 1/2 sum_i (y_d,i - y_i)^2`` (3.24),
``D_j = -dE/da_j`` is the error at the linear sum ``a_j = alpha_j + theta_j`` of
node j: ``D_j = y_d,j - y_j`` at the linear output layer (3.30) and
``D_j = f'(a_j) sum_k D_k w_kj`` at a hidden node (3.32), with (3.33)
``f' = (1 - x_j^2) / 2``, i.e. the output error back-propagated through the
layers above and multiplied by the node's sigmoid derivative. This is the
``delta_j`` of the delta rule (3.23) and, as the scan states ("e_j(k) =
delta_j(k)"), the ``e_j`` of the RLS update (3.34).

Back-propagation (3.23): ``Delta w_ji = mu D_j x_i`` and ``Delta theta_j = mu D_j``
(the bias is the weight of a constant input 1), plus ``momentum * Delta`` of
the previous sample if ``momentum > 0``. The scan has no momentum term: the
default 0 is the dissertation's rule.

RLS (3.34)-(3.36), per neuron j with input vector ``u_j = [x^{l-1}; 1]`` (the
outputs of the layer below and the bias input 1) and weight vector
``w_j = [w_j1 .. w_jn; theta_j]``::

    F_j(k) = lambda^-1 P_j(k-1) u_j(k) / (1 + lambda^-1 u_j(k)^T P_j(k-1) u_j(k))
    w_j(k+1) = w_j(k) + F_j(k) e_j(k)
    P_j(k) = lambda^-1 P_j(k-1) - lambda^-1 F_j(k) u_j(k)^T P_j(k-1)

with ``P_j(0) = p0 I``. All neurons of one layer see the same input vector
``u_j`` (the scan: "u_j(k) ... containing all the x_i(k)'s of layer L_i"), so
with the same ``P_j(0)`` and ``lambda`` their matrices ``P_j`` are equal at
every k; the implementation keeps one matrix per layer, which is the per-neuron
algorithm exactly (tested against a literal per-neuron implementation), at
1/n_l of the cost. ``lam`` and ``p0`` may be given per layer. (3.35) is
evaluated as ``F = P u / (lambda + u^T P u)``, the same quantity. Since
``u^T F = q / (lambda + q)`` with ``q = u^T P u``, an update moves the linear
sum of neuron j by that fraction of ``e_j``: RLS is a normalised step on each
neuron's linear sum, of size near 1 while P is large, near ``1 - lambda``
once P has settled to about ``(1 - lambda) E[u u^T]^-1``.

Guarding P. With ``lambda < 1``, in directions the inputs do not excite,
(3.36) is ``P <- P / lambda``: it grows without bound (covariance wind-up),
then makes the weights jump. After each update ``P`` is re-symmetrised and, if
its trace exceeds ``trace_max`` (default ``trace(P(0)) = p0 (n + 1)``), scaled
down to it (a constant-trace bound, the choice made for the controllers' RLS in
``nn_controllers.rls``: scaling keeps what the data taught about the excited
directions, a reset to ``P(0)`` would throw it away; the price is that while
the bound acts the excited directions are scaled down too and learn at the
pace of ``lambda = 1``). ``trace_scalings`` counts the bound acting. Any sample
whose update would make ``P`` non-finite or a weight larger than
``WEIGHT_LIMIT`` (1e100) in magnitude is rejected: weights and P are kept,
``rejected`` counts it. Non-finite training data is refused with
``ValueError``. With weights below 1e100 and inputs clipped to 1e6 no sum can
overflow, so no NaN or inf can leave the trainers: a diverging
back-propagation (too large ``lr``) stalls with a large, finite MSE and a
count of rejected samples.

Learning curve: the MSE (mean over samples and outputs of ``(y_d - y)^2``) on
the training set (or ``eval_data``) before training and after each epoch, so
``curve[0]`` is the initial MSE and ``len(curve) == epochs + 1`` (fewer if
``target_mse`` stopped training early).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .mlp import INPUT_CLIP, Mlp


def _per_layer(value, n_layers: int, name: str, low: float, high: float, low_open: bool) -> list[float]:
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * n_layers
    if len(values) != n_layers:
        raise ValueError(f"{name} needs one value or one per layer ({n_layers}), got {len(values)}")
    out = []
    for v in values:
        v = float(v)
        ok = np.isfinite(v) and (v > low if low_open else v >= low) and v <= high
        if not ok:
            raise ValueError(f"{name} must be in {'(' if low_open else '['}{low}, {high}], got {v!r}")
        out.append(v)
    return out


WEIGHT_LIMIT = 1e100


def _finite(*arrays) -> bool:
    """True if every entry is finite (a NaN or inf anywhere makes the sum non-finite)."""
    return all(np.isfinite(np.sum(a)) for a in arrays)


def _bounded(*arrays) -> bool:
    """True if every entry is at most WEIGHT_LIMIT in magnitude (False for NaN)."""
    return all(np.abs(a).max() <= WEIGHT_LIMIT for a in arrays)


def _check_data(net: Mlp, X, Y) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    n_in, n_out = net.config.n_inputs, net.config.n_outputs
    if X.ndim == 1 and n_in == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[1] != n_in or X.shape[0] < 1:
        raise ValueError(f"X must be (samples, {n_in}), got shape {X.shape}")
    if Y.ndim == 1 and n_out == 1:
        Y = Y[:, None]
    if Y.shape != (X.shape[0], n_out):
        raise ValueError(f"Y must be ({X.shape[0]}, {n_out}), got shape {Y.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError("training data must be finite")
    return X, Y


class _Trainer:
    """Common part: the net as augmented matrices ``[W | theta]``, forward and error back-propagation."""

    def __init__(self, net: Mlp, order: str = "shuffle", seed: int = 0):
        if order not in ("shuffle", "cyclic"):
            raise ValueError(f"order must be 'shuffle' or 'cyclic', got {order!r}")
        self.config = net.config
        self.scaler = net.scaler
        self.Wa = [np.hstack([w, b[:, None]]) for w, b in zip(net.weights, net.biases)]
        self.order = order
        self.rng = np.random.default_rng(seed)
        self.samples = 0
        self.rejected = 0

    @property
    def net(self) -> Mlp:
        """The current weights as a new :class:`Mlp` (same sizes and scaler)."""
        return Mlp(self.config, [w[:, :-1] for w in self.Wa], [w[:, -1] for w in self.Wa], self.scaler)

    def _forward(self, x0: np.ndarray) -> list[np.ndarray]:
        """Augmented layer inputs ``u^l = [x^l; 1]`` for l = 0 .. L-1, then the output ``y``."""
        us = []
        x = x0
        last = len(self.Wa) - 1
        for l, w in enumerate(self.Wa):
            u = np.empty(x.shape[0] + 1)
            u[:-1] = x
            u[-1] = 1.0
            us.append(u)
            a = w @ u
            x = a if l == last else np.tanh(0.5 * a)        # (3.22), see mlp.bipolar_sigmoid
        us.append(x)
        return us

    def _deltas(self, us: list[np.ndarray], error: np.ndarray) -> list[np.ndarray]:
        """``D[l]`` at the linear sums of layer l+1: (3.30) at the output, (3.32)-(3.33) below."""
        D = [None] * len(self.Wa)
        D[-1] = error
        for l in range(len(self.Wa) - 2, -1, -1):
            x = us[l + 1][:-1]
            D[l] = 0.5 * (1.0 - x * x) * (D[l + 1] @ self.Wa[l + 1][:, :-1])
        return D

    def _update(self, us, D) -> bool:   # pragma: no cover - abstract
        raise NotImplementedError

    def predict(self, x) -> np.ndarray:
        """Output ``(n_L,)`` of the current weights for one raw input ``x`` (no :class:`Mlp` is built)."""
        x0 = np.clip(self.scaler.apply(np.asarray(x, dtype=float)), -INPUT_CLIP, INPUT_CLIP)
        return self._forward(x0)[-1]

    def step(self, x, y_d) -> np.ndarray:
        """Learn one sample (raw input ``x``, target ``y_d``); returns the a-priori error ``y_d - y``."""
        x0 = np.clip(self.scaler.apply(np.asarray(x, dtype=float)), -INPUT_CLIP, INPUT_CLIP)
        with np.errstate(over="ignore", invalid="ignore"):
            return self._step_scaled(x0, np.asarray(y_d, dtype=float).reshape(self.config.n_outputs))

    def _step_scaled(self, x0: np.ndarray, y_d: np.ndarray) -> np.ndarray:
        """One sample, input already scaled; the caller silences overflow warnings (rejected below)."""
        self.samples += 1
        us = self._forward(x0)
        error = y_d - us[-1]
        ok = _finite(error) and self._update(us, self._deltas(us, error))
        if not ok:
            self.rejected += 1
        return error

    def epoch(self, X, Y) -> None:
        """One pass over the data, sample by sample (rows of ``X``, ``Y``; raw inputs)."""
        X0 = np.clip(self.scaler.apply(np.asarray(X, dtype=float)), -INPUT_CLIP, INPUT_CLIP)
        Y = np.asarray(Y, dtype=float).reshape(X0.shape[0], self.config.n_outputs)
        idx = self.rng.permutation(X0.shape[0]) if self.order == "shuffle" else range(X0.shape[0])
        with np.errstate(over="ignore", invalid="ignore"):
            for i in idx:
                self._step_scaled(X0[i], Y[i])


class RlsTrainer(_Trainer):
    """Per-neuron RLS (3.34)-(3.36) with forgetting ``lam``, ``P(0) = p0 I`` and a bounded trace of P.

    ``P[l]`` is the (shared, see the module text) matrix of the neurons of
    layer l+1, of size ``n_l + 1``; ``trace_max`` (per layer or one value; None:
    ``p0 (n_l + 1)``) bounds its trace; ``trace_scalings`` counts the bound
    acting, ``rejected`` the samples refused as non-finite.
    """

    def __init__(self, net: Mlp, lam=0.99, p0=100.0, trace_max=None, order: str = "shuffle", seed: int = 0):
        super().__init__(net, order, seed)
        n = len(self.Wa)
        self.lam = _per_layer(lam, n, "lam (forgetting factor)", 0.0, 1.0, low_open=True)
        self.p0 = _per_layer(p0, n, "p0 (P(0) = p0 I)", 0.0, np.inf, low_open=True)
        sizes = [w.shape[1] for w in self.Wa]
        if trace_max is None:
            trace_max = [p * m for p, m in zip(self.p0, sizes)]
        self.trace_max = _per_layer(trace_max, n, "trace_max", 0.0, np.inf, low_open=True)
        self.P = [p * np.eye(m) for p, m in zip(self.p0, sizes)]
        self.trace_scalings = 0

    def _update(self, us, D) -> bool:
        new_W, new_P, scalings = [], [], 0
        for l, (w, P) in enumerate(zip(self.Wa, self.P)):
            u, lam = us[l], self.lam[l]
            Pu = P @ u
            q = float(u @ Pu)
            F = Pu / (lam + q)                                   # (3.35), numerator and denominator times lam
            new_W.append(w + np.outer(D[l], F))                  # (3.34): w_j += F e_j, every neuron j of the layer
            Pn = (P - np.outer(F, Pu)) / lam                     # (3.36); F u^T P = F (P u)^T, P symmetric
            Pn = 0.5 * (Pn + Pn.T)
            tr = float(np.trace(Pn))
            if tr > self.trace_max[l]:
                Pn *= self.trace_max[l] / tr
                scalings += 1
            new_P.append(Pn)
        if not (_bounded(*new_W) and _finite(*new_P)):
            return False
        self.Wa, self.P = new_W, new_P
        self.trace_scalings += scalings
        return True


class BackpropTrainer(_Trainer):
    """Gradient-descent back-propagation (3.23): ``Delta w_ji = lr D_j x_i`` (+ ``momentum`` x previous Delta)."""

    def __init__(self, net: Mlp, lr: float = 0.1, momentum: float = 0.0, order: str = "shuffle", seed: int = 0):
        super().__init__(net, order, seed)
        if not (np.isfinite(lr) and lr > 0):
            raise ValueError(f"lr (mu of (3.23)) must be positive, got {lr!r}")
        if not (np.isfinite(momentum) and 0 <= momentum < 1):
            raise ValueError(f"momentum must be in [0, 1), got {momentum!r}")
        self.lr = float(lr)
        self.momentum = float(momentum)
        self.velocity = [np.zeros_like(w) for w in self.Wa]

    def _update(self, us, D) -> bool:
        vel = [self.momentum * v + self.lr * np.outer(d, u) for v, d, u in zip(self.velocity, D, us)]
        new_W = [w + v for w, v in zip(self.Wa, vel)]
        if not _bounded(*new_W, *vel):
            return False
        self.Wa, self.velocity = new_W, vel
        return True


def _run(trainer: _Trainer, X, Y, epochs: int, eval_data, target_mse) -> tuple[Mlp, np.ndarray]:
    if not (isinstance(epochs, (int, np.integer)) and epochs >= 0):
        raise ValueError(f"epochs must be a non-negative integer, got {epochs!r}")
    EX, EY = (X, Y) if eval_data is None else _check_data(trainer.net, *eval_data)
    net = trainer.net
    curve = [net.mse(EX, EY)]
    for _ in range(int(epochs)):
        if target_mse is not None and curve[-1] <= target_mse:
            break
        trainer.epoch(X, Y)
        net = trainer.net
        curve.append(net.mse(EX, EY))
    return net, np.array(curve)


def train_rls(net: Mlp, X, Y, epochs: int, lam=0.99, p0=100.0, trace_max=None, order: str = "shuffle",
              seed: int = 0, eval_data=None, target_mse: float | None = None) -> tuple[Mlp, np.ndarray]:
    """Train a copy of ``net`` on ``(X, Y)`` by per-neuron RLS (3.34)-(3.36); returns ``(trained net, curve)``.

    ``net`` is not modified. ``lam`` forgetting factor in (0, 1], ``p0`` the
    initial ``P = p0 I``, both per layer or one value; ``trace_max`` bounds
    ``trace(P)`` (None: its initial value). ``curve[e]`` is the MSE after ``e``
    epochs (``eval_data=(X, Y)`` to measure it on other data); training stops
    early once the MSE is at most ``target_mse``. For the trainer's counters
    (rejected samples, trace scalings) use :class:`RlsTrainer` directly.
    """
    X, Y = _check_data(net, X, Y)
    return _run(RlsTrainer(net, lam, p0, trace_max, order, seed), X, Y, epochs, eval_data, target_mse)


def train_backprop(net: Mlp, X, Y, epochs: int, lr: float = 0.1, momentum: float = 0.0, order: str = "shuffle",
                   seed: int = 0, eval_data=None, target_mse: float | None = None) -> tuple[Mlp, np.ndarray]:
    """Train a copy of ``net`` on ``(X, Y)`` by on-line back-propagation (3.23); returns ``(trained net, curve)``.

    ``lr`` is mu of (3.23); ``momentum`` (not in the scan, default 0) adds a
    fraction of the previous step. Curve, ``eval_data`` and ``target_mse`` as
    in :func:`train_rls`.
    """
    X, Y = _check_data(net, X, Y)
    return _run(BackpropTrainer(net, lr, momentum, order, seed), X, Y, epochs, eval_data, target_mse)


def epochs_to_reach(curve: Sequence[float], threshold: float) -> int | None:
    """First epoch ``e`` with ``curve[e] <= threshold`` (0: already at start), None if never."""
    hits = np.flatnonzero(np.asarray(curve) <= threshold)
    return int(hits[0]) if hits.size else None
