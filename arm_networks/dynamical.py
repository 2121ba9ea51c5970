"""The dynamical (recurrent) network of Sec. 4.2, (4.2)-(4.11), pure numpy.

Structure. ``m`` inputs ``z``, ``n`` hidden dynamical nodes, one linear output::

    du/dt = -u + W g(u) + B z                      (4.2)
    y     = c^T u*                                 (4.3)
    u*    = W g(u*) + B z                          (4.4), (4.5)

``u*`` is the stable equilibrium of (4.2) for the input ``z``: the hidden
layer relaxes much faster than the weights learn, so only equilibria are ever
read. ``g`` is the scan's steep arctan sigmoid ``g(u) = (2/pi) atan(gain u)``
with ``gain = 20 pi`` by default (:class:`DynamicalConfig`). ``W`` (n x n) are
the recurrent weights, ``B`` (n x m) the input weights, ``c`` (n,) the output
weights. There are no biases: (4.2) has none.

Two readings of the output (``DynamicalConfig.output``). The scan prints
(4.3) and (4.8) with ``u*`` (``output="state"``, the default, the reading of
the issue and of SEED_NOTES). But it also claims (4.6) that ``W = 0`` gives
the standard 3-layer feed-forward net, which holds only if the output is
``y = c^T g(u*)`` (``output="sigmoid"``): with ``y = c^T u*`` and ``W = 0``
the net is the linear map ``c^T B z``. Both are implemented; with
``output="sigmoid"``, ``sigmoid="bipolar"`` (``g(u) = tanh(gain u / 2)``, the
MLP's (3.22)) and ``gain = 1``, ``W = 0`` is exactly the
:class:`~arm_networks.mlp.Mlp` ``(m, n, 1)`` with weights ``B``,
``c`` and zero biases (tested). See docs/decisions.md.

The equilibrium solver (:meth:`DynamicalNetwork.relax`). Fixed-point
iteration ``u <- W g(u) + B z`` started from the previous equilibrium
(:class:`Equilibrium` holds it), until ``sum|u_new - u| <= tol (1 + sum|u_new|)``
or ``max_iter`` iterations. Why fixed point and not Newton: a fixed point of
the iteration is attracting only if the spectral radius of ``W D`` (``D =
diag g'(u*)``) is below 1, so every equilibrium it converges to has the
eigenvalues of ``-I + W D`` in the left half plane: it is a *stable*
equilibrium of (4.2), as (4.3) requires; Newton converges to unstable ones
as happily. In the saturated region the steep sigmoid has ``g' ~ 0.01``, so
the iteration contracts by about ``0.01 |W|`` per step (a handful of
iterations, measured in ``make bench`` and docs/decisions.md).

Failure and fallback. If the iteration has not met the tolerance after
``max_iter`` iterations, or produces a non-finite value, the solve *fails*:
the state keeps its last good equilibrium (the fallback; before any success
it is the initial state, zeros by default), ``converged`` is False and
``failures`` counts it, and the output is ``c^T`` of that fallback (or
``c^T g(.)``). A non-finite or unconverged iterate is never returned or kept.
A non-finite input ``z`` fails the same way without iterating; finite inputs
are clipped to ``+-INPUT_CLIP`` (1e6, as the MLP's) and LMS refuses a step that
would make a weight exceed ``WEIGHT_LIMIT`` (1e100), so with weights built
below that bound every product stays finite.

Learning (4.7)-(4.11), :func:`lms_step`. With ``E = 1/2 (y_d - y)^2`` and the
equilibrium condition differentiated (implicit function theorem),
``du* = (I - W D)^-1 (dW g(u*) + dB z)``, so::

    dy/dc   = u*            (g(u*) for output="sigmoid")
    dy/dW   = lambda g(u*)^T,   dy/dB = lambda z^T
    lambda  = a + D W^T lambda,  a = c  (D c for output="sigmoid")

and the LMS step, with ``err = y_d - y`` and ``e = err lambda`` the output
error back-propagated to the hidden nodes (4.11)::

    c  += mu_1 err dy/dc                               (4.8)
    w_ij += mu_2 e_i g_j(u*_j)                         (4.9)
    b_ij += mu_3 e_i z_j                               (4.10)

``lambda`` is not computed with a matrix inverse: it is the fixed point of
``lambda <- a + D W^T lambda``, which contracts under exactly the condition
under which the forward iteration converged (``D W^T = (W D)^T``), and is
relaxed the same way (recurrent back-propagation). ``hidden_error="saturated"``
uses ``lambda = a`` instead: the scan's LMS form, exact when the equilibria
sit in the saturated region of g (``D -> 0``), which is the scan's stated
reason for needing no inverse. ``"adjoint"`` (default) is the exact gradient
(tested against finite differences).

Per-step cost. The relaxation and the sensitivity run in code unrolled for
the net's size (generated once per ``(n, m)``, plain float arithmetic: numpy's
per-call overhead is larger than the work on two or three entries); the state
holds tuples of floats, so no array is allocated per iteration. A two-node
net evaluates in about 6 us (6 iterations), an LMS step in about 25 us
(process time on a loaded 2-core machine; ``make bench`` row "dynamical
network"). ``z`` may be a list or tuple (cheapest) or an array.

Serialization. :meth:`DynamicalNetwork.to_dict` gives JSON-able floats (their
``repr`` round-trips float64 exactly) and a free ``provenance`` dict (data,
seed, passes, step sizes); :meth:`from_dict` restores the same net bit for
bit.

API summary::

    cfg = DynamicalConfig(n_inputs=2, n_hidden=2)
    net = DynamicalNetwork.identity(cfg, c=[0.1, 0.1])   # W = B = I (Example 4.1)
    eq = net.equilibrium()                              # relaxation state + diagnostics
    y = net.output(z, eq)                               # relax from eq.u, y (4.3)
    err = lms_step(net, eq, z, y_d, LmsConfig(0.5, 0.5, 0.0))   # one on-line step
    lms_update(net, eq, e, lms)                         # learn e at the equilibrium in eq
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

FORMAT = "nn_arm_control.dynamical"
INPUT_CLIP = 1e6        # as the MLP's: inputs beyond +-1e6 are clipped
WEIGHT_LIMIT = 1e100    # an LMS step that would make a weight larger is refused
VERSION = 1
DEFAULT_GAIN = 20.0 * math.pi
SIGMOIDS = ("atan", "bipolar")
OUTPUTS = ("state", "sigmoid")
HIDDEN_ERRORS = ("adjoint", "saturated")


@dataclass(frozen=True)
class DynamicalConfig:
    """Sizes, sigmoid and solver of a dynamical network (4.2)-(4.5)."""

    n_inputs: int
    n_hidden: int
    gain: float = DEFAULT_GAIN          # g(u) = (2/pi) atan(gain u)
    sigmoid: str = "atan"               # or "bipolar": tanh(gain u / 2), the MLP's (3.22)
    output: str = "state"               # y = c^T u* (4.3); "sigmoid": y = c^T g(u*)
    tol: float = 1e-10                  # relative step tolerance of the fixed-point iteration
    max_iter: int = 100                 # iteration cap per solve

    def __post_init__(self):
        for name in ("n_inputs", "n_hidden", "max_iter"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("gain", "tol"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.sigmoid not in SIGMOIDS:
            raise ValueError(f"sigmoid must be one of {SIGMOIDS}, got {self.sigmoid!r}")
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {OUTPUTS}, got {self.output!r}")

    @property
    def n_params(self) -> int:
        n, m = self.n_hidden, self.n_inputs
        return n + n * n + n * m


@dataclass(frozen=True)
class LmsConfig:
    """Step sizes of (4.8)-(4.10) and the hidden-error form of (4.11)."""

    mu1: float = 0.5                    # output weights c (4.8)
    mu2: float = 0.5                    # recurrent weights W (4.9)
    mu3: float = 0.0                    # input weights B (4.10)
    hidden_error: str = "adjoint"       # exact gradient; "saturated": lambda = c (D -> 0)

    def __post_init__(self):
        for name in ("mu1", "mu2", "mu3"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.hidden_error not in HIDDEN_ERRORS:
            raise ValueError(f"hidden_error must be one of {HIDDEN_ERRORS}, got {self.hidden_error!r}")


class Equilibrium:
    """Mutable relaxation state of one network: the last good equilibrium and diagnostics.

    ``u`` the last converged equilibrium (the start of the next relaxation and
    the fallback), ``g`` its sigmoid outputs ``g(u)``, ``z`` the input it is the
    equilibrium for; ``converged`` and ``iterations`` describe the last solve;
    ``solves`` and ``failures`` count them all; ``max_iterations`` is the
    largest iteration count of a converged solve, ``total_iterations`` their sum. Held as tuples of floats
    (the solver's kernel works on Python floats); the properties give arrays.
    """

    __slots__ = ("_u", "_g", "_z", "converged", "iterations", "solves", "failures", "max_iterations",
                 "total_iterations")

    def __init__(self, n: int, m: int, u0=None):
        u = np.zeros(n) if u0 is None else np.array(u0, dtype=float).reshape(n)
        if not np.all(np.isfinite(u)):
            raise ValueError("initial state must be finite")
        self._u = tuple(u.tolist())
        self._g = (0.0,) * n
        self._z = (0.0,) * m
        self.converged = True
        self.iterations = 0
        self.solves = 0
        self.failures = 0
        self.max_iterations = 0
        self.total_iterations = 0

    @property
    def u(self) -> np.ndarray:
        return np.array(self._u)

    @property
    def g(self) -> np.ndarray:
        return np.array(self._g)

    @property
    def z(self) -> np.ndarray:
        return np.array(self._z)

    def copy(self) -> "Equilibrium":
        other = Equilibrium.__new__(Equilibrium)
        for k in self.__slots__:
            setattr(other, k, getattr(self, k))
        return other


def _tuple(names) -> str:
    return "(" + "".join(f"{x}, " for x in names) + ")"


def _relax_source(n: int, m: int) -> str:
    """Source of the fixed-point relaxation (4.4) unrolled for n hidden nodes and m inputs.

    Unrolled scalar code is about ten times faster than numpy on vectors of
    two or three entries (numpy's per-call overhead dominates); the step is the
    L1 norm of ``u_new - u``, NaN/inf-propagating, so a non-finite iterate
    stops the loop at once.
    """
    N, M = range(n), range(m)
    L = ["def relax(W, B, z, u, f, k, s, tol, cap):",
         f"    {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)} = W",
         f"    {_tuple(_tuple(f'b{i}_{j}' for j in M) for i in N)} = B",
         f"    {_tuple(f'z{j}' for j in M)} = z",
         f"    {_tuple(f'u{i}' for i in N)} = u"]
    L += [f"    c{i} = " + " + ".join(f"b{i}_{j} * z{j}" for j in M) for i in N]
    L.append("    for it in range(1, cap + 1):")
    L += [f"        g{i} = s * f(k * u{i})" for i in N]
    L += [f"        v{i} = c{i} + " + " + ".join(f"w{i}_{j} * g{j}" for j in N) for i in N]
    L.append("        step = " + " + ".join(f"abs(v{i} - u{i})" for i in N))
    L += [f"        u{i} = v{i}" for i in N]
    L += ["        if not step < INF:",
          "            return None, it",
          "        if step <= tol * (1.0 + " + " + ".join(f"abs(u{i})" for i in N) + "):",
          f"            return {_tuple(f'u{i}' for i in N)}, it",
          "    return None, cap"]
    return "\n".join(L) + "\n"


def _adjoint_source(n: int) -> str:
    """Source of the sensitivity relaxation ``lambda <- a + D W^T lambda`` unrolled for n nodes."""
    N = range(n)
    L = ["def adjoint(W, a, d, tol, cap):",
         f"    {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)} = W",
         f"    {_tuple(f'a{i}' for i in N)} = a",
         f"    {_tuple(f'd{i}' for i in N)} = d",
         f"    {_tuple(f'l{i}' for i in N)} = a",
         "    for it in range(1, cap + 1):"]
    L += [f"        v{i} = a{i} + d{i} * (" + " + ".join(f"w{j}_{i} * l{j}" for j in N) + ")" for i in N]
    L.append("        step = " + " + ".join(f"abs(v{i} - l{i})" for i in N))
    L += [f"        l{i} = v{i}" for i in N]
    L += ["        if not step < INF:",
          "            return None, it",
          "        if step <= tol * (1.0 + " + " + ".join(f"abs(l{i})" for i in N) + "):",
          f"            return {_tuple(f'l{i}' for i in N)}, it",
          "    return None, cap"]
    return "\n".join(L) + "\n"


@lru_cache(maxsize=None)
def _kernels(n: int, m: int):
    """The compiled (relax, adjoint) pair for n hidden nodes and m inputs (pure functions, cached)."""
    scope = {"INF": math.inf}
    exec(compile(_relax_source(n, m), f"<dynamical relax n={n} m={m}>", "exec"), scope)
    exec(compile(_adjoint_source(n), f"<dynamical adjoint n={n}>", "exec"), scope)
    return scope["relax"], scope["adjoint"]


def _array(values, shape, name) -> np.ndarray:
    a = np.array(values, dtype=float)
    if a.shape != shape:
        try:
            a = a.reshape(shape)
        except ValueError:
            raise ValueError(f"{name} must have shape {shape}, got {np.shape(values)}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


class DynamicalNetwork:
    """The weights ``c``, ``W``, ``B`` of a dynamical network with a :class:`DynamicalConfig`.

    The weight arrays are owned by the network and changed in place by
    :func:`lms_step` (on-line learning); :meth:`copy` to keep a snapshot.
    """

    def __init__(self, config: DynamicalConfig, c, W, B, provenance: dict | None = None):
        self.config = config
        n, m = config.n_hidden, config.n_inputs
        self.c = _array(c, (n,), "c")
        self.W = _array(W, (n, n), "W")
        self.B = _array(B, (n, m), "B")
        self.provenance = dict(provenance or {})
        atan = config.sigmoid == "atan"
        self._f = math.atan if atan else math.tanh
        self._k = config.gain if atan else 0.5 * config.gain   # argument scale
        self._s = 2.0 / math.pi if atan else 1.0                # output scale
        self._relax, self._adjoint = _kernels(n, m)

    @classmethod
    def identity(cls, config: DynamicalConfig, c=None, provenance: dict | None = None) -> "DynamicalNetwork":
        """``W = I``, ``B = I`` (the first ``min(n, m)`` diagonal), ``c`` given or zeros: Example 4.1's start."""
        n, m = config.n_hidden, config.n_inputs
        return cls(config, np.zeros(n) if c is None else c, np.eye(n), np.eye(n, m), provenance)

    def copy(self) -> "DynamicalNetwork":
        return DynamicalNetwork(self.config, self.c, self.W, self.B, self.provenance)

    def equilibrium(self, u0=None) -> Equilibrium:
        """A fresh relaxation state (``u0``: the first start and fallback, default zeros)."""
        return Equilibrium(self.config.n_hidden, self.config.n_inputs, u0)

    # ------------------------------------------------------------------ sigmoid
    def g(self, u) -> np.ndarray:
        """The sigmoid: ``(2/pi) atan(gain u)`` or ``tanh(gain u / 2)``."""
        u = np.asarray(u, dtype=float)
        return self._s * (np.arctan(self._k * u) if self.config.sigmoid == "atan" else np.tanh(self._k * u))

    def g_prime(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        if self.config.sigmoid == "atan":
            return self._s * self._k / (1.0 + (self._k * u) ** 2)
        t = np.tanh(self._k * u)
        return self._k * (1.0 - t * t)

    # ------------------------------------------------------------------ equilibrium
    def relax(self, z, eq: Equilibrium) -> bool:
        """Solve ``u* = W g(u*) + B z`` (4.4) from ``eq.u``; True if converged.

        ``z``: a sequence of ``n_inputs`` floats (list, tuple or array). On
        success the state holds the new equilibrium; on failure (cap reached,
        non-finite iterate or input) it keeps the last good one.
        ``eq.converged``, ``eq.iterations``, ``eq.failures`` report it.
        """
        cfg = self.config
        zt = z.tolist() if isinstance(z, np.ndarray) else list(map(float, z))
        eq.solves += 1
        if not all(map(math.isfinite, zt)):
            eq.iterations = 0
            eq.converged = False
            eq.failures += 1
            return False
        zt = tuple([x if -INPUT_CLIP <= x <= INPUT_CLIP else math.copysign(INPUT_CLIP, x) for x in zt])
        u, it = self._relax(self.W.tolist(), self.B.tolist(), zt, eq._u, self._f, self._k, self._s,
                            cfg.tol, cfg.max_iter)
        eq.iterations = it
        if u is None:
            eq.converged = False
            eq.failures += 1
            return False
        f, k, s = self._f, self._k, self._s
        eq._u = u
        eq._g = tuple([s * f(k * x) for x in u])
        eq._z = zt
        eq.converged = True
        eq.total_iterations += it
        if it > eq.max_iterations:
            eq.max_iterations = it
        return True

    def read(self, eq: Equilibrium) -> float:
        """The output (4.3) at the state's equilibrium: ``c^T u*`` (or ``c^T g(u*)``)."""
        v = eq._u if self.config.output == "state" else eq._g
        return sum([ci * vi for ci, vi in zip(self.c.tolist(), v)])

    def output(self, z, eq: Equilibrium) -> float:
        """Relax to the equilibrium for ``z`` and read (4.3); on failure, read the fallback."""
        self.relax(z, eq)
        return self.read(eq)

    __call__ = output

    def outputs(self, Z, eq: Equilibrium | None = None) -> np.ndarray:
        """Outputs for a sequence of inputs (rows of ``Z``), each relaxed from the previous one."""
        eq = self.equilibrium() if eq is None else eq
        Z = np.asarray(Z, dtype=float).reshape(-1, self.config.n_inputs)
        return np.array([self.output(z, eq) for z in Z.tolist()])

    # ------------------------------------------------------------------ gradient
    def hidden_sensitivity(self, eq: Equilibrium, form: str = "adjoint") -> tuple[np.ndarray, bool]:
        """``lambda = dy/d(B z)`` at ``eq``'s equilibrium: the fixed point of ``lambda <- a + D W^T lambda``.

        ``a = c`` (``D c`` for ``output="sigmoid"``), ``D = diag g'(u*)``. Relaxed
        with the solver's tolerance and cap (no matrix inverse); returns
        ``(lambda, converged)``; not converged: ``lambda = a``.
        ``form="saturated"``: ``lambda = a`` (the ``D W^T`` term dropped).
        """
        lam, ok = self._sensitivity(eq, form)
        return np.array(lam), ok

    def _sensitivity(self, eq: Equilibrium, form: str) -> tuple[tuple, bool]:
        f, k, s = self._f, self._k, self._s
        if self.config.sigmoid == "atan":
            d = [s * k / (1.0 + (k * x) * (k * x)) for x in eq._u]
        else:
            d = [k * (1.0 - t * t) for t in map(f, [k * x for x in eq._u])]
        c = self.c.tolist()
        a = tuple(c) if self.config.output == "state" else tuple([ci * di for ci, di in zip(c, d)])
        if form == "saturated":
            return a, True
        lam, _ = self._adjoint(self.W.tolist(), a, d, self.config.tol, self.config.max_iter)
        return (a, False) if lam is None else (lam, True)

    def gradient(self, z, eq: Equilibrium, form: str = "adjoint") -> dict:
        """``y`` and ``dy/dc``, ``dy/dW``, ``dy/dB`` at the equilibrium for ``z`` relaxed from ``eq``.

        Keys: ``y``, ``c``, ``W``, ``B``, ``converged`` (both the equilibrium
        and the sensitivity). Implicit function theorem, see the module text.
        """
        ok = self.relax(z, eq)
        y = self.read(eq)
        lam, ok_lam = self.hidden_sensitivity(eq, form)
        dc = eq.u if self.config.output == "state" else eq.g
        return {"y": y, "c": dc, "W": np.outer(lam, eq.g), "B": np.outer(lam, eq.z),
                "converged": bool(ok and ok_lam)}

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "config": asdict(self.config),
                "sigmoid_text": ("g(u) = (2/pi) atan(gain u)" if self.config.sigmoid == "atan"
                                 else "g(u) = tanh(gain u / 2)"),
                "c": self.c.tolist(), "W": self.W.tolist(), "B": self.B.tolist(),
                "provenance": self.provenance}

    @classmethod
    def from_dict(cls, d: dict) -> "DynamicalNetwork":
        if not isinstance(d, dict) or d.get("format") != FORMAT or d.get("version") != VERSION:
            got = (d.get("format"), d.get("version")) if isinstance(d, dict) else type(d).__name__
            raise ValueError(f"not an {FORMAT} version {VERSION} dict: {got!r}")
        try:
            config = DynamicalConfig(**d["config"])
            return cls(config, d["c"], d["W"], d["B"], d.get("provenance"))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed {FORMAT} dict: {exc}") from None

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path) -> "DynamicalNetwork":
        return cls.from_dict(json.loads(Path(path).read_text()))

    def __eq__(self, other) -> bool:
        return (isinstance(other, DynamicalNetwork) and self.config == other.config
                and np.array_equal(self.c, other.c) and np.array_equal(self.W, other.W)
                and np.array_equal(self.B, other.B) and self.provenance == other.provenance)

    def __repr__(self) -> str:
        c = self.config
        return f"DynamicalNetwork(n_inputs={c.n_inputs}, n_hidden={c.n_hidden}, gain={c.gain:g})"


def lms_step(net: DynamicalNetwork, eq: Equilibrium, z, y_d: float, lms: LmsConfig,
             scale: float = 1.0) -> float:
    """One on-line LMS step (4.8)-(4.11) on ``(z, y_d)``; returns the a-priori error ``y_d - y``.

    Relaxes from ``eq``, then updates ``net.c``, ``net.W``, ``net.B`` in place.
    ``scale`` multiplies the error used in the update (the identification
    model (4.13) trains NN_psi on the error times ``u(k-1)``); the returned
    error is the unscaled one. Nothing is learnt if the equilibrium or the
    sensitivity did not converge (the gradient at a fallback state is not the
    gradient at ``z``; the failure is in ``eq.failures``) or if the step would
    make a weight non-finite.
    """
    ok = net.relax(z, eq)
    err = float(y_d) - net.read(eq)
    if ok:
        lms_update(net, eq, err * scale, lms)
    return err


def lms_update(net: DynamicalNetwork, eq: Equilibrium, e: float, lms: LmsConfig) -> bool:
    """The weight update of (4.8)-(4.10) for output error ``e`` at the equilibrium held in ``eq``.

    For callers that relaxed already (``net.output(z, eq)``) and learn from an
    error known later, as the identification model does. Returns False, and
    changes nothing, if the last solve did not converge, the sensitivity does
    not converge, ``e`` is not finite or a weight would leave the bound.
    """
    if not (eq.converged and math.isfinite(e)):
        return False
    lam, ok_lam = net._sensitivity(eq, lms.hidden_error)
    if not ok_lam:
        return False
    g = eq._g
    dc = eq._u if net.config.output == "state" else g
    a1, a2, a3 = lms.mu1 * e, lms.mu2 * e, lms.mu3 * e
    new_c = [ci + a1 * x for ci, x in zip(net.c.tolist(), dc)]                         # (4.8)
    new_W = [[w + a2 * li * gj for w, gj in zip(row, g)]                              # (4.9), e_i = e lambda_i (4.11)
             for row, li in zip(net.W.tolist(), lam)]
    total = sum(new_c) + sum([sum(row) for row in new_W])
    if a3:
        new_B = [[b + a3 * li * zj for b, zj in zip(row, eq._z)] for row, li in zip(net.B.tolist(), lam)]   # (4.10)
        total += sum([sum(row) for row in new_B])
    if not (math.isfinite(total) and max(map(abs, new_c)) <= WEIGHT_LIMIT
            and max([max(map(abs, row)) for row in new_W]) <= WEIGHT_LIMIT
            and (not a3 or max([max(map(abs, row)) for row in new_B]) <= WEIGHT_LIMIT)):
        return False
    net.c[:] = new_c
    net.W[:] = new_W
    if a3:
        net.B[:] = new_B
    return True
