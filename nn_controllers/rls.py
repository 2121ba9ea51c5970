"""Recursive least squares with forgetting: Landau's parameter adaptation algorithm (3.16)-(3.18).

For a linear-in-the-parameters model ``y(k) = theta^T phi(k-1)`` the estimator
keeps ``theta^`` and the adaptation gain matrix ``F`` and, for each new sample:

* a-priori error (3.16): ``eps(k) = y(k) - theta^(k-1)^T phi(k-1)``
* estimate (3.17): ``theta^(k) = theta^(k-1) + F(k-1) phi(k-1) eps(k) / (1 + phi(k-1)^T F(k-1) phi(k-1))``
* gain (3.18): ``F(k) = (1/lambda) [F(k-1) - F(k-1) phi phi^T F(k-1) / (lambda + phi^T F(k-1) phi)]``

with ``F(0) = 10000 I`` and ``lambda = 0.98`` in the dissertation (Sec. 3.3.1).
For ``lambda = 1`` this is exactly least squares on all the data with the
prior ``theta^(0)`` weighted by ``F(0)^-1``; for ``lambda < 1`` the estimate
step uses ``F(k-1)`` and ``1 + phi^T F phi`` as printed (Landau's a-priori form),
not the ``lambda + phi^T F phi`` of exponentially weighted least squares: the
difference is a factor of order ``lambda`` in the step, and the scan's form is
what is implemented.

Covariance bound. With ``lambda < 1`` and no excitation (``phi`` constant or
zero: the arm at rest) (3.18) reduces to ``F(k) = F(k-1)/lambda`` in the
unexcited directions: ``0.98^-k`` doubles every 34 samples and overflows
float64 after about 35 000 samples (6 min at 100 Hz); long before that the
huge gain makes the estimate jump at the first noise or unmodelled effect
once excitation returns (covariance wind-up and "bursting").
The estimator therefore bounds ``trace(F)`` by ``trace_max`` (default
``trace(F(0))``): when an update exceeds it, ``F`` is scaled down to the bound
(a constant-trace algorithm). Scaling was chosen over resetting ``F`` to
``F(0)``: a reset discards what the data taught about the well-excited
directions and makes every parameter jump at once when excitation returns,
while scaling keeps the shape of ``F`` and only caps its size, so adaptation
stays as alert as it was at start and no more. ``F`` is also re-symmetrised
after each update so rounding cannot make it indefinite.

Non-finite data. A sample with a non-finite regressor or measurement, or
whose update would produce a non-finite estimate or gain, is rejected: the old
estimate and gain are kept, ``rejected`` counts it, and ``update`` returns 0.
Nothing non-finite ever leaves the estimator.

Stability advice: ``lambda`` in [0.95, 1]; below ~0.95 the memory (about
``1/(1 - lambda)`` samples) is shorter than the number of samples needed to
separate correlated regressors and the estimate becomes noisy. Scale the
regressor entries to similar magnitudes if ``F(0)`` is a multiple of ``I``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class RlsState:
    """The changing part of an estimator: estimate, gain matrix, rejected-sample count."""

    theta: np.ndarray
    gain: np.ndarray
    rejected: int = 0

    def copy(self) -> "RlsState":
        return RlsState(self.theta.copy(), self.gain.copy(), self.rejected)


class Rls:
    """RLS with forgetting (3.17)-(3.18) and a bounded trace of the gain matrix.

    ``n`` parameters; ``theta0`` the initial estimate (zeros if None); ``f0`` the
    initial gain ``F(0) = f0 I``; ``forgetting`` is lambda in (0, 1];
    ``trace_max`` bounds ``trace(F)`` (None: ``n f0``, the initial trace).
    """

    def __init__(self, n: int, theta0=None, f0: float = 1e4, forgetting: float = 0.98,
                 trace_max: float | None = None):
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"n must be a positive number of parameters, got {n!r}")
        if not (np.isfinite(f0) and f0 > 0):
            raise ValueError(f"f0 (initial gain F(0) = f0 I) must be positive and finite, got {f0!r}")
        if not (np.isfinite(forgetting) and 0 < forgetting <= 1):
            raise ValueError(f"forgetting factor lambda must be in (0, 1], got {forgetting!r}; "
                             "0.98 is the dissertation's value")
        trace_max = n * f0 if trace_max is None else trace_max
        if not (np.isfinite(trace_max) and trace_max > 0):
            raise ValueError(f"trace_max must be positive and finite, got {trace_max!r}; "
                             "None uses trace(F(0))")
        self.n = int(n)
        self.f0 = float(f0)
        self.forgetting = float(forgetting)
        self.trace_max = float(trace_max)
        self.state = self.initial_state(theta0)

    def initial_state(self, theta0=None) -> RlsState:
        """``theta^(0) = theta0`` (zeros if None) and ``F(0) = f0 I``."""
        theta = np.zeros(self.n) if theta0 is None else np.array(theta0, dtype=float)
        if theta.shape != (self.n,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta0 must be {self.n} finite values, got {theta0!r}")
        return RlsState(theta, self.f0 * np.eye(self.n))

    def reset(self, theta0=None) -> None:
        self.state = self.initial_state(theta0)

    @property
    def theta(self) -> np.ndarray:
        return self.state.theta

    @property
    def gain(self) -> np.ndarray:
        return self.state.gain

    def predict(self, phi) -> float:
        """``theta^T phi`` with the current estimate."""
        return float(self.state.theta @ np.asarray(phi, dtype=float))

    def update(self, phi, y) -> float:
        """Learn from ``y(k)`` explained by ``phi(k-1)``; returns the a-priori error eps(k).

        A non-finite sample is rejected (state unchanged, 0 returned, counted).
        """
        s = self.state
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.n,):
            raise ValueError(f"phi must have {self.n} entries, got shape {phi.shape}")
        y = float(y)
        if not (np.all(np.isfinite(phi)) and np.isfinite(y)):
            s.rejected += 1
            return 0.0
        with np.errstate(over="ignore", invalid="ignore"):
            eps = y - float(s.theta @ phi)
            f_phi = s.gain @ phi
            q = float(phi @ f_phi)
            theta = s.theta + f_phi * (eps / (1.0 + q))
            gain = (s.gain - np.outer(f_phi, f_phi) / (self.forgetting + q)) / self.forgetting
            gain = 0.5 * (gain + gain.T)
            trace = float(np.trace(gain))
            if trace > self.trace_max:
                gain *= self.trace_max / trace
        if not (np.isfinite(eps) and np.all(np.isfinite(theta)) and np.all(np.isfinite(gain))):
            s.rejected += 1
            return 0.0
        s.theta, s.gain = theta, gain
        return eps
