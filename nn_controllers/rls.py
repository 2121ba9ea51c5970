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

Cost. An update runs at every sample of every joint's MRAC, on 3 to 11
parameters, where each numpy call costs far more than its arithmetic. The
update therefore makes as few calls as give the same bits (see
:meth:`Rls.update_unchecked`); :meth:`Rls._update_reference` is the
equations as printed, and takes every sample the fast path cannot vouch for.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

_F64 = np.dtype(np.float64)
_isfinite, _multiply, _divide, _subtract = math.isfinite, np.multiply, np.divide, np.subtract

# Magnitude below which every entry of theta, F, phi and y keeps an update (n <= 1000) far
# from overflow: products stay below ~1e130, so no floating-point exception can occur and
# the caller need not suppress warnings (see Rls.moderate). Realistic values are below 1e7.
MODERATE = 1e20
_MODERATE_SQ = MODERATE * MODERATE
_TINY = 1.0 / MODERATE


def _pairwise(terms: list[str]) -> str:
    """numpy's pairwise summation of ``terms`` (``pairwise_sum`` in its loops_utils.h.src:
    sequential below 8 terms, 8 interleaved partial sums up to 128, halves above), as a
    Python expression."""
    n = len(terms)
    if n < 8:
        expr = terms[0]
        for t in terms[1:]:
            expr = f"({expr} + {t})"
        return expr
    if n <= 128:
        r, i = list(terms[:8]), 8
        while i < n - n % 8:
            r = [f"({r[j]} + {terms[i + j]})" for j in range(8)]
            i += 8
        expr = f"((({r[0]} + {r[1]}) + ({r[2]} + {r[3]})) + (({r[4]} + {r[5]}) + ({r[6]} + {r[7]})))"
        for t in terms[i:]:
            expr = f"({expr} + {t})"
        return expr
    half = n // 2
    half -= half % 8
    return f"({_pairwise(terms[:half])} + {_pairwise(terms[half:])})"


@lru_cache(maxsize=None)
def _diagonal_sum(n: int):
    """A function of the diagonal of an n x n matrix (a list of floats) that returns its trace
    bit for bit as ``ndarray.trace`` does (0 + the pairwise sum of the diagonal) in Python
    arithmetic, a fraction of the cost of numpy's reduction on a small matrix; None if this
    numpy sums differently (checked here on random matrices): the caller then keeps
    ``ndarray.trace``."""
    terms = [f"d{i}" for i in range(n)]
    source = f"def diagonal_sum(d):\n    {', '.join(terms)}, = d\n    return 0.0 + {_pairwise(terms)}\n"
    namespace: dict = {}
    exec(source, namespace)  # generated from n alone
    fn = namespace["diagonal_sum"]
    rng = np.random.default_rng(n)
    for _ in range(40):
        m = rng.normal(size=(n, n)) * 10.0 ** rng.integers(-9, 10, size=(n, n))
        if np.float64(fn(m.diagonal().tolist())).tobytes() != m.trace().tobytes():
            return None
    return fn


@dataclass
class RlsState:
    """The changing part of an estimator: estimate, gain matrix, rejected-sample count.

    :meth:`Rls.update` replaces ``theta`` and ``gain`` by new arrays (it never writes into
    the old ones); the estimator's own are views of one (n+1) x n array, gain on top of
    theta, so that one operation updates both. To change the gain, assign a new array: the
    estimator relies on the gains it produced itself being exactly symmetric (see
    :meth:`Rls.update_unchecked`).
    """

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
        # Scalars of the update as 0-d arrays, which a ufunc takes faster than Python floats.
        self._lambda, self._denominator, self._ratio = np.zeros(()), np.zeros(()), np.zeros(())
        self.forgetting = float(forgetting)
        self.trace_max = float(trace_max)
        # The column that multiplies phi^T F(k-1) in the update: F(k-1) phi(k-1), then -eps/(1+q).
        self._column = np.empty((self.n + 1, 1))
        self._f = self._column[:self.n, 0]
        self._step = self._column[self.n:, 0].reshape(())   # 0-d view of its last entry
        self._diagonal_sum = _diagonal_sum(self.n)
        self._moderate_sq = _MODERATE_SQ if self.n <= 1000 else -1.0  # see `moderate`
        self.reset(theta0)

    @property
    def forgetting(self) -> float:
        return self._forgetting

    @forgetting.setter
    def forgetting(self, value: float) -> None:
        self._forgetting = value
        self._lambda[()] = value

    @property
    def state(self) -> RlsState:
        return self._state

    @state.setter
    def state(self, state: RlsState) -> None:
        self._state = state
        # The (n+1) x n array of the gain (top) and theta (bottom row) this estimator produced
        # last, and the views of it it put into the state; the gain is exactly symmetric. A
        # state assigned from outside is not known to be: its first update symmetrises.
        self._stack = self._gain = self._theta = None
        # (theta, gain) as above if all their entries are below MODERATE (see `moderate`).
        self._moderate = None

    def _store(self, theta: np.ndarray, gain: np.ndarray) -> None:
        """Make (theta, gain), gain exactly symmetric, the state, as views of one stack."""
        n = self.n
        stack = np.empty((n + 1, n))
        stack[:n], stack[n] = gain, theta
        s = self._state
        s.theta, s.gain = theta, gain = stack[n], stack[:n]
        self._stack, self._gain, self._theta = stack, gain, theta
        flat = stack.ravel()
        with np.errstate(over="ignore", invalid="ignore"):
            self._moderate = (theta, gain) if flat.dot(flat) < self._moderate_sq else None

    def initial_state(self, theta0=None) -> RlsState:
        """``theta^(0) = theta0`` (zeros if None) and ``F(0) = f0 I``."""
        theta = np.zeros(self.n) if theta0 is None else np.array(theta0, dtype=float)
        if theta.shape != (self.n,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta0 must be {self.n} finite values, got {theta0!r}")
        return RlsState(theta, self.f0 * np.eye(self.n))

    def reset(self, theta0=None) -> None:
        self.state = s = self.initial_state(theta0)
        self._store(s.theta, s.gain)  # f0 I is symmetric

    @property
    def theta(self) -> np.ndarray:
        return self._state.theta

    @property
    def gain(self) -> np.ndarray:
        return self._state.gain

    @property
    def moderate(self) -> bool:
        """True if theta and F are the ones this estimator produced and every entry is below
        :data:`MODERATE` in magnitude, and lambda >= 1/MODERATE: an update with phi and y
        finite and below MODERATE then raises no floating-point exception (below ~1e130
        throughout), so it needs no ``np.errstate``. Writing into theta in place keeps the
        flag: keep such entries below MODERATE (the MRAC's b_0 projection does), or assign a
        new array."""
        m = self._moderate
        s = self._state
        return m is not None and m[0] is s.theta and m[1] is s.gain and self._forgetting >= _TINY

    def predict(self, phi) -> float:
        """``theta^T phi`` with the current estimate."""
        return float(self._state.theta @ np.asarray(phi, dtype=float))

    def update(self, phi, y) -> float:
        """Learn from ``y(k)`` explained by ``phi(k-1)``; returns the a-priori error eps(k).

        A non-finite sample is rejected (state unchanged, 0 returned, counted).
        """
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.n,):
            raise ValueError(f"phi must have {self.n} entries, got shape {phi.shape}")
        y = float(y)
        with np.errstate(over="ignore", invalid="ignore"):
            if phi.dtype is not _F64 or not phi.flags.c_contiguous:
                return self._update_reference(phi, y)
            return self.update_unchecked(phi, y)

    def update_unchecked(self, phi: np.ndarray, y: float) -> float:
        """:meth:`update` for a caller that guarantees ``phi`` a C-contiguous float64 array of
        ``n`` entries and ``y`` a float, and either holds ``np.errstate(over="ignore",
        invalid="ignore")`` or has found :attr:`moderate` true and every entry of phi and y
        finite and below :data:`MODERATE` in magnitude. Same arithmetic, same result, same
        rejections as :meth:`_update_reference`, in fewer array operations:

        * ``ndarray.dot`` for ``@`` (the same BLAS call); scalars in 0-d arrays; the trace
          summed in Python in numpy's order (:func:`_diagonal_sum`);
        * (3.17) and (3.18) in one pass over the stack S = [F; theta^T]: with f = F phi,
          c = eps / (1 + q) and the column w = [f; -c], the product w f^T holds
          ``f_i f_j`` in the rows of F (divided by lambda + q before, and the difference
          by lambda after, the subtraction from S) and ``-c f_j`` in the last, where
          S minus it is ``theta_j - (-c f_j) = theta_j + c f_j``: bit for bit, as IEEE
          negation is exact and ``x - (-y)`` is ``x + y``;
        * a non-finite phi or y makes ``eps`` non-finite (``x * inf`` and ``x * nan`` are
          never finite), so checking ``eps`` rejects the same samples as checking phi and y;
        * F(k) is symmetrised only if F(k-1) is not known to be exactly symmetric: with
          F(k-1) symmetric, (3.18) gives an exactly symmetric F(k) (``f_i f_j = f_j f_i``)
          and ``0.5 (F + F^T)`` returns it bit for bit, unless ``2 F_ij`` overflowed -
          excluded, with every non-finite entry of F(k) and theta(k), by a finite sum of
          the squares of the stack.

        Any other sample (a non-finite eps, a gain from outside, ``1 + q`` or ``lambda + q``
        within 1/MODERATE of 0, a non-finite result) goes to :meth:`_update_reference`.
        """
        s = self._state
        theta, gain = s.theta, s.gain
        stack = self._stack
        if gain is not self._gain:
            return self._reference(phi, y)
        if theta is not self._theta:      # assigned from outside (e.g. known parameters)
            if not (type(theta) is np.ndarray and theta.dtype is _F64 and theta.shape == (self.n,)):
                return self._reference(phi, y)
            stack = stack.copy()
            stack[self.n] = theta
        eps = y - float(theta.dot(phi))                                             # (3.16)
        if not _isfinite(eps):
            return self._reference(phi, y)
        n, column = self.n, self._column
        f_phi = gain.dot(phi, out=self._f)
        q = float(phi.dot(f_phi))
        one_q, lam_q = 1.0 + q, self._forgetting + q
        if not (abs(one_q) > _TINY and abs(lam_q) > _TINY):
            return self._reference(phi, y)
        self._step[()] = -(eps / one_q)
        self._denominator[()] = lam_q
        new = _multiply(column, f_phi)                                            # (3.17), (3.18)
        top = new[:n]
        _divide(top, self._denominator, out=top)
        _subtract(stack, new, out=new)
        _divide(top, self._lambda, out=top)
        flat = new.ravel()
        squares = flat.dot(flat)
        if not _isfinite(squares):
            return self._reference(phi, y)
        diagonal_sum = self._diagonal_sum
        trace = diagonal_sum(top.diagonal().tolist()) if diagonal_sum is not None else float(top.trace())
        if trace > self.trace_max:
            self._ratio[()] = self.trace_max / trace
            _multiply(top, self._ratio, out=top)
        theta = new[n]
        s.theta, s.gain = theta, top
        self._stack, self._gain, self._theta = new, top, theta
        self._moderate = (theta, top) if squares < self._moderate_sq else None
        return eps

    def _reference(self, phi: np.ndarray, y: float) -> float:
        with np.errstate(over="ignore", invalid="ignore"):
            return self._update_reference(phi, y)

    def _update_reference(self, phi: np.ndarray, y: float) -> float:
        """One update exactly as (3.16)-(3.18) read, with every check (see :meth:`update_unchecked`);
        the caller holds ``np.errstate(over="ignore", invalid="ignore")``."""
        s = self._state
        if not (np.all(np.isfinite(phi)) and np.isfinite(y)):
            s.rejected += 1
            return 0.0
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
        self._store(theta, gain)
        return eps
