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

The equilibrium solver (:meth:`DynamicalNetwork.relax`). ``u*`` must be a
*stable* equilibrium of (4.2): one where the Jacobian ``J = -I + W D``
(``D = diag g'(u*)``) is Hurwitz (every eigenvalue has a negative real part).
Two stages, both started from the previous equilibrium (:class:`Equilibrium`
holds it):

1. Fast path: the fixed-point iteration ``u <- W g(u) + B z`` until
   ``sum|u_new - u| <= tol (1 + sum|u_new|)`` or ``max_iter`` iterations
   (``u_new - u`` is the right-hand side ``F(u)`` of (4.2), so this is a
   residual test). It converges only where the spectral radius of ``W D`` is
   below 1; where it does, the point is accepted if ``J`` is Hurwitz
   (Gershgorin discs in the left half plane, the cheap test that holds in the
   saturated region where ``g' ~ 0.01``, else the eigenvalues). A handful of
   iterations (``make bench``).
2. Relaxation along (4.2) itself, when the fast path does not converge or
   stops at an unstable point (it stops at once at a start that is an
   equilibrium, e.g. ``u = 0`` for ``B z = 0``, stable or not): the
   trajectory of du/dt = F(u) from the same start, integrated by adaptive
   linearly implicit Euler steps (at most ``RELAX_MAX_STEPS`` steps and
   ``RELAX_MAX_TIME`` time units), and, once
   the residual is below ``NEWTON_SWITCH``, Newton's method on ``F(u) = 0``
   (at most ``NEWTON_MAX_ITER`` iterations) to the fast path's tolerance.
   Newton's result is accepted only if ``J`` is Hurwitz there; otherwise the
   integration goes on. Stable equilibria attract the trajectory, and the
   trajectory is what (4.2) defines, so the equilibrium found is the one the
   network's own dynamics reach from the previous state, whatever the
   spectral radius of ``W D`` (up to 16 in Example 4.4, where the fixed point
   fails).

Where both stages converge from the same start to the same equilibrium they
agree within the tolerance (tested), so the fast path changes no result the
dynamics would give. See docs/decisions.md (2026-12-20).

Failure and fallback. The solve *fails* if neither stage reaches a stable
equilibrium: the trajectory has not settled within the step or time bound
(a limit cycle, or a slow approach), or it rests at an unstable equilibrium
(a start exactly at one: the dynamics stay there), or a value is not finite.
Then the state keeps its last good equilibrium (the fallback; before any
success it is the initial state, zeros by default), ``converged`` is False,
``failures`` counts it, and a record of it (solve index, reason, input,
start, residual, steps) is kept in ``Equilibrium.failure_log`` (the first
``FAILURE_LOG`` of them; ``failure_reasons`` counts all by reason). The
output is ``c^T`` of that fallback (or ``c^T g(.)``). A non-finite,
unconverged or unstable point is never returned or kept. A non-finite input
``z`` fails the same way without iterating; finite inputs are clipped to
``+-INPUT_CLIP`` (1e6, as the MLP's) and LMS refuses a step that would make a
weight exceed ``WEIGHT_LIMIT`` (1e100), so with weights built below that
bound every product stays finite.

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

``lambda`` is first relaxed as the fixed point of ``lambda <- a + D W^T
lambda`` (recurrent back-propagation), which contracts under exactly the
condition under which the forward iteration converges (``D W^T = (W D)^T``);
at a stable equilibrium the relaxation found (spectral radius of ``W D`` at
or above 1) it does not, and ``lambda`` is the solution of the linear system
``(I - D W^T) lambda = a`` (non-singular there: ``J`` is Hurwitz, so 1 is not
an eigenvalue of ``W D``). ``hidden_error="saturated"``
uses ``lambda = a`` instead: the scan's LMS form, exact when the equilibria
sit in the saturated region of g (``D -> 0``), which is the scan's stated
reason for needing no inverse. ``"adjoint"`` (default) is the exact gradient
(tested against finite differences).

Per-step cost. The relaxation, the sensitivity, the stability test's
Gershgorin discs, ``g``, ``g'``, the read-out, the input test and the LMS update run in code
unrolled for the net's size (generated once per ``(n, m, sigmoid)``, plain
float arithmetic in the order of the list definitions, so the same bits:
numpy's per-call overhead is larger than the work on two or three entries);
the state and the weights are held as tuples of floats, so a solve converts
nothing and allocates no array (the weights are read-only arrays on request;
assigning one checks it). That halved a solve and an LMS step against the
first unrolled version, which converted the weights per call (docs/performance.md;
``make bench`` row "dynamical network" for the time on this machine). ``z``
may be a list or tuple (cheapest) or an array.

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

from . import frozen_solve

FORMAT = "nn_arm_control.dynamical"
INPUT_CLIP = 1e6        # as the MLP's: inputs beyond +-1e6 are clipped
WEIGHT_LIMIT = 1e100    # an LMS step that would make a weight larger is refused
VERSION = 1
DEFAULT_GAIN = 20.0 * math.pi
SIGMOIDS = ("atan", "bipolar")
OUTPUTS = ("state", "sigmoid")
HIDDEN_ERRORS = ("adjoint", "saturated")
RELAX_MAX_STEPS = 300    # integration steps of (4.2) per solve when the fixed point fails
RELAX_MAX_TIME = 200.0   # and time units of (4.2) (its slowest time constant is 1, in saturation)
RELAX_RTOL = 1e-4        # local error tolerance of the integration (relative to 1 + |u|)
NEWTON_SWITCH = 1e-3     # residual sum|F(u)| / (1 + sum|u + F(u)|) below which Newton finishes
NEWTON_MAX_ITER = 20     # Newton iterations per attempt
FAILURE_LOG = 100        # failure records kept per Equilibrium (all are counted)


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
    equilibrium for; ``converged``, ``iterations`` (fixed-point iterations) and
    ``steps`` (integration steps of (4.2), 0 if the fast path was accepted)
    describe the last solve; ``solves`` and ``failures`` count them all,
    ``dynamics_solves`` those that needed the relaxation along (4.2),
    ``unstable_rejected`` the fast-path results refused as unstable;
    ``max_iterations`` is the largest iteration count of a converged solve,
    ``total_iterations`` their sum. ``failure_log`` holds a record (dict) of
    each of the first ``FAILURE_LOG`` failures, ``failure_reasons`` counts all
    failures by reason. Held as tuples of floats (the solver's kernel works on
    Python floats); the properties give arrays.
    """

    __slots__ = ("_u", "_g", "_z", "converged", "iterations", "steps", "solves", "failures", "max_iterations",
                 "total_iterations", "dynamics_solves", "unstable_rejected", "failure_log", "failure_reasons")

    def __init__(self, n: int, m: int, u0=None):
        u = np.zeros(n) if u0 is None else np.array(u0, dtype=float).reshape(n)
        if not np.all(np.isfinite(u)):
            raise ValueError("initial state must be finite")
        self._u = tuple(u.tolist())
        self._g = (0.0,) * n
        self._z = (0.0,) * m
        self.converged = True
        self.iterations = 0
        self.steps = 0
        self.solves = 0
        self.failures = 0
        self.max_iterations = 0
        self.total_iterations = 0
        self.dynamics_solves = 0
        self.unstable_rejected = 0
        self.failure_log: list[dict] = []
        self.failure_reasons: dict[str, int] = {}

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
        other.failure_log = [dict(r) for r in self.failure_log]
        other.failure_reasons = dict(self.failure_reasons)
        return other

    def _fail(self, reason: str, z, start, residual: float, iterations: int, steps: int) -> bool:
        self.converged = False
        self.failures += 1
        self.failure_reasons[reason] = self.failure_reasons.get(reason, 0) + 1
        if len(self.failure_log) < FAILURE_LOG:
            self.failure_log.append({"solve": self.solves, "reason": reason, "z": list(z), "start": list(start),
                                     "residual": residual, "iterations": iterations, "steps": steps})
        return False


def _tuple(names) -> str:
    return "(" + "".join(f"{x}, " for x in names) + ")"


def _iteration_lines(N, M, g_of, before_loop=()) -> list[str]:
    """The lines both generated solvers share: ``c = B z``, then each iteration's
    ``g = g(u)``, ``v = c + W g``, its L1 step and ``u = v`` (``g_of``: the source of ``g`` at
    a name); ``before_loop`` goes between ``c`` and the loop."""
    L = [f"    c{i} = " + " + ".join(f"b{i}_{j} * z{j}" for j in M) for i in N]
    L += list(before_loop)
    L.append("    for it in range(1, cap + 1):")
    L += [f"        g{i} = {g_of(f'u{i}')}" for i in N]
    L += [f"        v{i} = c{i} + " + " + ".join(f"w{i}_{j} * g{j}" for j in N) for i in N]
    L.append("        step = " + " + ".join(f"abs(v{i} - u{i})" for i in N))
    L += [f"        u{i} = v{i}" for i in N]
    return L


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
    L += _iteration_lines(N, M, lambda x: f"s * f(k * {x})")
    L += ["        if not step < INF:",
          "            return None, it",
          "        if step <= tol * (1.0 + " + " + ".join(f"abs(u{i})" for i in N) + "):",
          f"            return {_tuple(f'u{i}' for i in N)}, it",
          "    return None, cap"]
    return "\n".join(L) + "\n"


def _solve_source(n: int, m: int, sigmoid: str, output: str) -> str:
    """Source of the whole common-case solve: the input test, the relaxation, ``g(u*)``, the
    Gershgorin test and the read-out, fused into one call.

    Each quantity is the expression of its own kernel (:func:`_inside_source`,
    :func:`_relax_source`, :func:`_stable_source`, :func:`_sigmoid_source`), so the
    same bits; ``g(u*)`` and ``g'(u*)`` share the sigmoid's ``f(k u)`` (bipolar), and the
    bipolar ``s = 1`` is left out (``1.0 * x`` is ``x``). One more test per iteration skips
    the convergence test's sum while the step is above ``quick``, twice the largest value
    its threshold ``tol (1 + sum|u|)`` can take: every iterate is ``c + W g`` with
    ``|g| <= 1``, so ``sum|u| <= sum|c| + sum|W|`` (``wabs``), and the factor 2 covers the
    rounding of both sides; the iterations, their order and the result are those of
    ``relax``. The source is ``bind(f, k, s, tol, cap)``, which returns ``solve(W, B, c, z,
    eq, wabs)`` with the net's constants bound. Where Gershgorin decides stability, ``solve``
    records the solve in ``eq`` as :meth:`DynamicalNetwork.relax` does and returns the output
    ``y`` (a float); otherwise it changes nothing and returns None for an input outside the
    clip (the caller takes the general path), ``(None, None, None, it, None)`` where the
    iteration did not converge, else ``(u, g, y, it, d)`` with ``d = g'(u*)`` (the
    eigenvalues decide).
    """
    N, M = range(n), range(m)
    bip = sigmoid == "bipolar"
    g_of = (lambda x: f"f(k * {x})") if bip else (lambda x: f"s * f(k * {x})")
    L = ["def solve(W, B, c, z, eq, wabs):",
         f"    {_tuple(f'z{j}' for j in M)} = z",
         "    if not (" + " and ".join(f"-CLIP <= z{j} <= CLIP" for j in M) + "):",
         "        return None",
         f"    {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)} = W",
         f"    {_tuple(_tuple(f'b{i}_{j}' for j in M) for i in N)} = B",
         f"    {_tuple(f'u{i}' for i in N)} = eq._u"]
    quick = "    quick = 2.0 * tol * (1.0 + (wabs + " + " + ".join(f"abs(c{i})" for i in N) + "))"
    L += _iteration_lines(N, M, g_of, before_loop=[quick])
    L += ["        if quick < step < INF:",
          "            continue",
          "        if not step < INF:",
          "            return None, None, None, it, None",
          "        if step <= tol * (1.0 + " + " + ".join(f"abs(u{i})" for i in N) + "):",
          "            break",
          "    else:",
          "        return None, None, None, cap, None"]
    if bip:
        for i in N:
            L += [f"    t{i} = f(k * u{i})", f"    d{i} = k * (1.0 - t{i} * t{i})"]
        gs = [f"t{i}" for i in N]
    else:
        L += [f"    t{i} = s * f(k * u{i})" for i in N]
        L += _derivative_lines(n, sigmoid, "    ")
        gs = [f"t{i}" for i in N]
    L += [f"    x{i}_{j} = w{i}_{j} * d{j}" for i in N for j in N]
    L.append(f"    {_tuple(f'o{i}' for i in N)} = c")
    read = [f"u{i}" for i in N] if output == "state" else gs
    L.append("    y = 0 + " + " + ".join(f"o{i} * {v}" for i, v in zip(N, read)))

    def disc(centre, others):
        return f"x{centre} + (0 + " + " + ".join(f"abs(x{o})" for o in others) + ")" if others else f"x{centre}"
    rows = " and ".join(disc(f"{i}_{i}", [f"{i}_{j}" for j in N if j != i]) + " < 1.0" for i in N)
    cols = " and ".join(disc(f"{j}_{j}", [f"{i}_{j}" for i in N if i != j]) + " < 1.0" for j in N)
    out = f"{_tuple(f'u{i}' for i in N)}, {_tuple(gs)}, y, it"
    L += [f"    if ({rows}) or ({cols}):",
          "        eq.solves += 1",
          "        eq.steps = 0",
          "        eq.iterations = it",
          f"        eq._u = {_tuple(f'u{i}' for i in N)}",
          f"        eq._g = {_tuple(gs)}",
          "        eq._z = z",
          "        eq.converged = True",
          "        eq.total_iterations += it",
          "        if it > eq.max_iterations:",
          "            eq.max_iterations = it",
          "        return y",
          f"    return {out}, {_tuple(f'd{i}' for i in N)}"]
    # The net's constants bound once (fewer arguments per call).
    L = ["def bind(f, k, s, tol, cap):"] + ["    " + line for line in L] + ["    return solve"]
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


def _derivative_lines(n: int, sigmoid: str, indent: str) -> list[str]:
    """``d<i> = g'(u<i>)``, operation for operation as :meth:`DynamicalNetwork.g_prime` does it per entry."""
    if sigmoid == "atan":
        return [f"{indent}d{i} = s * k / (1.0 + (k * u{i}) * (k * u{i}))" for i in range(n)]
    return [f"{indent}t{i} = f(k * u{i})\n{indent}d{i} = k * (1.0 - t{i} * t{i})" for i in range(n)]


def _stable_source(n: int, sigmoid: str) -> str:
    """Source of the cheap stability test at ``u``: ``(d, verdict)``, ``d = g'(u)`` and verdict True where
    Gershgorin's discs of ``W D`` (rows, then columns) put ``-I + W D`` in the left half plane, else None
    (undecided: the eigenvalues decide). The sums are those of :meth:`DynamicalNetwork._hurwitz_lists`,
    in the same order (``sum`` starts at 0)."""
    N = range(n)
    L = ["def stable(W, u, f, k, s):",
         f"    {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)} = W",
         f"    {_tuple(f'u{i}' for i in N)} = u"]
    L += _derivative_lines(n, sigmoid, "    ")
    L += [f"    x{i}_{j} = w{i}_{j} * d{j}" for i in N for j in N]
    L.append(f"    d = {_tuple(f'd{i}' for i in N)}")

    def disc(centre, others):
        return f"x{centre} + (0 + " + " + ".join(f"abs(x{o})" for o in others) + ")" if others else f"x{centre}"
    rows = " and ".join(disc(f"{i}_{i}", [f"{i}_{j}" for j in N if j != i]) + " < 1.0" for i in N)
    cols = " and ".join(disc(f"{j}_{j}", [f"{i}_{j}" for i in N if i != j]) + " < 1.0" for j in N)
    L += [f"    if {rows}:", "        return d, True", f"    if {cols}:", "        return d, True",
          "    return d, None"]
    return "\n".join(L) + "\n"


def _sigmoid_source(n: int, sigmoid: str) -> str:
    """Source of ``g(u)`` and ``g'(u)`` for n nodes as tuples, and of ``c . v`` as ``sum`` computes it on
    Python 3.11 (from 0, left to right)."""
    N = range(n)
    return "\n".join([
        "def sigmoid(u, f, k, s):",
        f"    {_tuple(f'u{i}' for i in N)} = u",
        "    return " + _tuple(f"s * f(k * u{i})" for i in N),
        "def derivative(u, f, k, s):",
        f"    {_tuple(f'u{i}' for i in N)} = u",
        *_derivative_lines(n, sigmoid, "    "),
        "    return " + _tuple(f"d{i}" for i in N),
        "def dot(c, v):",
        f"    {_tuple(f'c{i}' for i in N)} = c",
        f"    {_tuple(f'v{i}' for i in N)} = v",
        "    return 0 + " + " + ".join(f"c{i} * v{i}" for i in N)]) + "\n"


def _update_source(n: int, m: int) -> str:
    """Source of the weight update (4.8)-(4.10): the new ``(c, W, B)`` as tuples (``B`` None when
    ``a3`` is 0: unchanged), or None if a new weight is not finite or beyond ``WEIGHT_LIMIT`` (NaN fails
    ``abs(x) <= LIMIT``). Each weight's expression is that of :func:`lms_update`'s list form."""
    N, M = range(n), range(m)
    L = ["def update(c, W, B, dc, g, z, lam, a1, a2, a3):",
         f"    {_tuple(f'c{i}' for i in N)} = c",
         f"    {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)} = W",
         f"    {_tuple(f'e{i}' for i in N)} = dc",
         f"    {_tuple(f'g{j}' for j in N)} = g",
         f"    {_tuple(f'l{i}' for i in N)} = lam"]
    L += [f"    c{i} = c{i} + a1 * e{i}" for i in N]
    L += [f"    w{i}_{j} = w{i}_{j} + a2 * l{i} * g{j}" for i in N for j in N]
    L.append("    if not (" + " and ".join([f"abs(c{i}) <= LIMIT" for i in N]
                                          + [f"abs(w{i}_{j}) <= LIMIT" for i in N for j in N]) + "):")
    L.append("        return None")
    L.append(f"    new = ({_tuple(f'c{i}' for i in N)}, {_tuple(_tuple(f'w{i}_{j}' for j in N) for i in N)})")
    L.append("    if not a3:")
    L.append("        return new + (None,)")
    L += [f"    {_tuple(_tuple(f'b{i}_{j}' for j in M) for i in N)} = B",
          f"    {_tuple(f'z{j}' for j in M)} = z"]
    L += [f"    b{i}_{j} = b{i}_{j} + a3 * l{i} * z{j}" for i in N for j in M]
    L.append("    if not (" + " and ".join(f"abs(b{i}_{j}) <= LIMIT" for i in N for j in M) + "):")
    L.append("        return None")
    L.append(f"    return new + ({_tuple(_tuple(f'b{i}_{j}' for j in M) for i in N)},)")
    return "\n".join(L) + "\n"


def _inside_source(m: int) -> str:
    """Source of the common-case input test: every entry finite and within +-INPUT_CLIP (NaN fails)."""
    M = range(m)
    return "\n".join(["def inside(z):", f"    {_tuple(f'z{j}' for j in M)} = z",
                      "    return " + " and ".join(f"-CLIP <= z{j} <= CLIP" for j in M)]) + "\n"


@lru_cache(maxsize=None)
def _solve_kernel(n: int, m: int, sigmoid: str, output: str):
    """The compiled ``bind`` of :func:`_solve_source` (a pure function, cached)."""
    scope = {"INF": math.inf, "CLIP": INPUT_CLIP}
    exec(compile(_solve_source(n, m, sigmoid, output), f"<dynamical solve n={n} m={m} {sigmoid} {output}>",
                 "exec"), scope)
    return scope["bind"]


@lru_cache(maxsize=None)
def _kernels(n: int, m: int, sigmoid: str = "atan"):
    """The compiled kernels for n hidden nodes, m inputs and the sigmoid (pure functions, cached):
    relax, adjoint, stable, sigmoid, derivative, dot, inside, update."""
    scope = {"INF": math.inf, "CLIP": INPUT_CLIP, "LIMIT": WEIGHT_LIMIT}
    exec(compile(_relax_source(n, m), f"<dynamical relax n={n} m={m}>", "exec"), scope)
    exec(compile(_adjoint_source(n), f"<dynamical adjoint n={n}>", "exec"), scope)
    exec(compile(_stable_source(n, sigmoid), f"<dynamical stable n={n} {sigmoid}>", "exec"), scope)
    exec(compile(_sigmoid_source(n, sigmoid), f"<dynamical sigmoid n={n} {sigmoid}>", "exec"), scope)
    exec(compile(_inside_source(m), f"<dynamical inside m={m}>", "exec"), scope)
    exec(compile(_update_source(n, m), f"<dynamical update n={n} m={m}>", "exec"), scope)
    return tuple(scope[k] for k in ("relax", "adjoint", "stable", "sigmoid", "derivative", "dot", "inside", "update"))


def _frozen(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.flags.writeable = False
    return a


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

    The weights are held as tuples of floats, what the kernels read: no
    conversion per solve. ``c``, ``W`` and ``B`` give them as read-only arrays
    (built when first read after a change); assigning one (``net.W = ...``)
    checks its shape and finiteness, as the constructor does. :func:`lms_step`
    replaces them (on-line learning); :meth:`copy` to keep a snapshot.
    """

    def __init__(self, config: DynamicalConfig, c, W, B, provenance: dict | None = None):
        self.config = config
        n, m = config.n_hidden, config.n_inputs
        self._wabs = (None, 0.0)    # (the W tuple, its sum|w|): the solve's bound, kept per W
        self.c, self.W, self.B = c, W, B
        self.provenance = dict(provenance or {})
        atan = config.sigmoid == "atan"
        self._f = math.atan if atan else math.tanh
        self._k = config.gain if atan else 0.5 * config.gain   # argument scale
        self._s = 2.0 / math.pi if atan else 1.0                # output scale
        for name, kernel in zip(self._KERNELS, _kernels(n, m, config.sigmoid)):
            setattr(self, name, kernel)
        self._solve = _solve_kernel(n, m, config.sigmoid, config.output)(self._f, self._k, self._s, config.tol,
                                                                         config.max_iter)

    # The kernels are generated code (not picklable): a pickled net carries its config and rebuilds them.
    _KERNELS = ("_relax", "_adjoint", "_stable", "_sigmoid", "_derivative", "_dot", "_inside", "_update")
    _NOT_PICKLED = _KERNELS + ("_solve", "_ca", "_Wa", "_Ba", "_wabs")

    def __getstate__(self) -> dict:
        # Without the read-only array copies either: an unpickled array would be writeable.
        return {k: v for k, v in self.__dict__.items() if k not in self._NOT_PICKLED}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._ca = self._Wa = self._Ba = None
        self._wabs = (None, 0.0)
        c = self.config
        for name, kernel in zip(self._KERNELS, _kernels(c.n_hidden, c.n_inputs, c.sigmoid)):
            setattr(self, name, kernel)
        self._solve = _solve_kernel(c.n_hidden, c.n_inputs, c.sigmoid, c.output)(self._f, self._k, self._s, c.tol,
                                                                                c.max_iter)

    # ------------------------------------------------------------------ weights
    @property
    def c(self) -> np.ndarray:
        if self._ca is None:
            self._ca = _frozen(self._c)
        return self._ca

    @c.setter
    def c(self, values) -> None:
        self._c, self._ca = tuple(_array(values, (self.config.n_hidden,), "c").tolist()), None

    @property
    def W(self) -> np.ndarray:
        if self._Wa is None:
            self._Wa = _frozen(self._W)
        return self._Wa

    @W.setter
    def W(self, values) -> None:
        n = self.config.n_hidden
        self._W, self._Wa = tuple(map(tuple, _array(values, (n, n), "W").tolist())), None

    @property
    def B(self) -> np.ndarray:
        if self._Ba is None:
            self._Ba = _frozen(self._B)
        return self._Ba

    @B.setter
    def B(self, values) -> None:
        shape = (self.config.n_hidden, self.config.n_inputs)
        self._B, self._Ba = tuple(map(tuple, _array(values, shape, "B").tolist())), None

    @classmethod
    def identity(cls, config: DynamicalConfig, c=None, provenance: dict | None = None) -> "DynamicalNetwork":
        """``W = I``, ``B = I`` (the first ``min(n, m)`` diagonal), ``c`` given or zeros: Example 4.1's start."""
        n, m = config.n_hidden, config.n_inputs
        return cls(config, np.zeros(n) if c is None else c, np.eye(n), np.eye(n, m), provenance)

    def copy(self) -> "DynamicalNetwork":
        """An independent net with the same weights: the weight tuples are shared (immutable; every
        change replaces them), so a copy costs no conversion or check."""
        other = DynamicalNetwork.__new__(DynamicalNetwork)
        other.__dict__.update(self.__dict__)
        other.provenance = dict(self.provenance)
        return other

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
        """Solve for the stable equilibrium of (4.2) for input ``z`` from ``eq.u``; True if found.

        ``z``: a sequence of ``n_inputs`` floats (list, tuple or array). The
        fixed-point iteration (4.4) first, accepted if it converges to a point
        where ``-I + W D`` is Hurwitz; else the relaxation along (4.2) from the
        same start, finished by Newton (:meth:`relax_dynamics`). On success the
        state holds the new equilibrium; on failure (no stable equilibrium
        reached, non-finite input) it keeps the last good one, and the failure
        is counted and recorded (``eq.failures``, ``eq.failure_log``).
        """
        return self._output(tuple(z.tolist() if isinstance(z, np.ndarray) else map(float, z)), eq) is not None

    def output_floats(self, z: tuple, eq: Equilibrium) -> float:
        """:meth:`output` for ``z`` a tuple of ``n_inputs`` Python floats (no conversion: for callers
        that build their inputs as floats; anything else is the caller's error). Non-finite or
        out-of-range entries are handled as by :meth:`output`."""
        y = self._output(z, eq)
        return self.read(eq) if y is None else y

    def _output(self, zt: tuple, eq: Equilibrium) -> float | None:
        """Relax for the tuple of floats ``zt``; the output (4.3) at the new equilibrium, or None where
        the solve failed (``eq`` keeps its last good equilibrium)."""
        W = self._W
        if self._wabs[0] is not W:
            self._wabs = (W, sum(abs(w) for row in W for w in row))
        r = self._solve(W, self._B, self._c, zt, eq, self._wabs[1])
        if r.__class__ is float:      # the common case, recorded in eq by the kernel
            return r
        return self._general(zt, eq, r)

    def frozen_solver(self):
        """``solve(z, eq)``: :meth:`_output` for a tuple of floats ``z``, for a net that will not change
        (a copy nobody trains): the common case compiled by numba with this net's present weights
        (:mod:`.frozen_solve`), the general path otherwise. Same results as :meth:`output_floats` on
        these weights, bit for bit. The kernel is called through its entry point, without numba's
        dispatch (:func:`.frozen_solve.entry`); another sequence of numbers is taken as its
        floats (at a cost); a ``z`` of another length than the net's inputs is refused (ValueError)."""
        cfg = self.config
        P = frozen_solve.pack(self._W, self._B, self._c, self._k, self._s, cfg.tol, INPUT_CLIP)
        mode = frozen_solve.mode_of(cfg.sigmoid, cfg.output)
        cap, n, m = cfg.max_iter, cfg.n_hidden, cfg.n_inputs
        general, read = self._general, self.read
        STABLE, NOT_CONVERGED, REFUSED, UNDECIDED = (frozen_solve.STABLE, frozen_solve.NOT_CONVERGED,
                                                     frozen_solve.REFUSED, frozen_solve.UNDECIDED)
        call = frozen_solve.entry(m, n)

        def solve(z, eq):
            try:
                code, y, u, g, d, it = call(z, eq._u, P, mode, cap)
            except (TypeError, ValueError):   # not tuples of numbers of the net's sizes (numba's unboxing)
                z = tuple(map(float, z))
                if len(z) != m or len(eq._u) != n:
                    raise ValueError(f"z must have {m} entries and eq be of this net's {n} nodes, "
                                     f"got {len(z)} and {len(eq._u)}") from None
                code, y, u, g, d, it = call(z, tuple(map(float, eq._u)), P, mode, cap)
            if code == STABLE:
                eq.solves += 1
                eq.steps = 0
                eq.iterations = it
                eq._u = u
                eq._g = g
                eq._z = z
                eq.converged = True
                eq.total_iterations += it
                if it > eq.max_iterations:
                    eq.max_iterations = it
                return y
            if code == REFUSED:
                r = None
            elif code == NOT_CONVERGED:
                r = None, None, None, it, None
            elif code == UNDECIDED:
                r = u, g, y, it, d
            else:     # WRONG_SHAPE cannot come from an entry point typed to this net's sizes
                raise RuntimeError(f"the frozen solve answered {code}")
            y = general(z, eq, r)
            return read(eq) if y is None else y
        return solve

    def _general(self, zt: tuple, eq: Equilibrium, r) -> float | None:
        """The solve where the fused kernel's common case did not apply (``r``: its answer)."""
        cfg = self.config
        W = self._W
        eq.solves += 1
        eq.steps = 0
        if r is None:       # an input outside the clip or not finite
            if not all(map(math.isfinite, zt)):
                eq.iterations = 0
                eq._fail("non-finite input", list(zt), eq._u, math.nan, 0, 0)
                return None
            zt = tuple([x if -INPUT_CLIP <= x <= INPUT_CLIP else math.copysign(INPUT_CLIP, x) for x in zt])
            u, it = self._relax(W, self._B, zt, eq._u, self._f, self._k, self._s, cfg.tol, cfg.max_iter)
            g = y = None
            stable = u is not None and self._hurwitz(W, u)
        else:
            u, g, y, it, d = r
            stable = u is not None and (d is None or self._hurwitz_lists(W, d))
        eq.iterations = it
        if u is not None and not stable:
            eq.unstable_rejected += 1
            u = None
        if u is None:
            eq.dynamics_solves += 1
            u, steps, reason, residual = self._dynamics(zt, eq._u)
            eq.steps = steps
            if u is None:
                eq._fail(reason, zt, eq._u, residual, it, steps)
                return None
            g = y = None
        eq._u = u
        eq._g = self._sigmoid(u, self._f, self._k, self._s) if g is None else g
        eq._z = zt
        eq.converged = True
        eq.total_iterations += it
        if it > eq.max_iterations:
            eq.max_iterations = it
        return self.read(eq) if y is None else y

    def relax_dynamics(self, z, u0) -> tuple[np.ndarray | None, dict]:
        """The relaxation stage alone: integrate (4.2) from ``u0`` for input ``z``, finish with Newton.

        Returns ``(u, info)``: ``u`` the stable equilibrium reached (None if
        none), ``info`` with ``steps``, ``reason`` (None on success) and
        ``residual``. For tests and studies; :meth:`relax` uses it when the
        fast path fails.
        """
        zt = tuple(float(x) for x in np.asarray(z, dtype=float).reshape(self.config.n_inputs))
        u, steps, reason, residual = self._dynamics(zt, tuple(np.asarray(u0, dtype=float).reshape(-1).tolist()))
        return (None if u is None else np.array(u)), {"steps": steps, "reason": reason, "residual": residual}

    def jacobian(self, u) -> np.ndarray:
        """``J = -I + W D(u)``, the Jacobian of the right-hand side of (4.2) at ``u``."""
        u = np.asarray(u, dtype=float)
        return self.W * self.g_prime(u)[None, :] - np.eye(self.config.n_hidden)

    def _hurwitz(self, W, u) -> bool:
        """Whether ``-I + W D(u)`` is Hurwitz: Gershgorin first (rows, then columns; the unrolled
        ``stable`` kernel), else the eigenvalues (:meth:`_hurwitz_lists`)."""
        d, verdict = self._stable(W, u, self._f, self._k, self._s)
        return True if verdict else self._hurwitz_lists(W, d)

    @staticmethod
    def _hurwitz_lists(W, d) -> bool:
        """The test on ``W`` (rows) and ``d = g'(u)`` in list form: the definition the kernel unrolls."""
        WD = [[w * dj for w, dj in zip(row, d)] for row in W]
        n = len(d)
        if all(WD[i][i] + sum(abs(WD[i][j]) for j in range(n) if j != i) < 1.0 for i in range(n)):
            return True
        if all(WD[j][j] + sum(abs(WD[i][j]) for i in range(n) if i != j) < 1.0 for j in range(n)):
            return True
        ev = np.linalg.eigvals(np.array(WD) - np.eye(n))
        return bool(np.all(np.isfinite(ev)) and np.max(ev.real) < 0.0)

    def _dynamics(self, zt: tuple, u0: tuple):
        """Integrate du/dt = F(u) = -u + W g(u) + B z (4.2) from ``u0``; Newton once the residual is small.

        Linearly implicit (Rosenbrock) Euler steps ``(I - h J(u)) du = h F(u)``,
        L-stable, so the steep sigmoid's stiffness (``g'(0) = 40``, and any
        weight size) never forces tiny steps; the step ``h`` is controlled by
        the local error estimate ``h/2 |F(u_new) - F(u)|`` below
        ``RELAX_RTOL (1 + |u|)`` (max norm). At most ``RELAX_MAX_STEPS`` steps or
        ``RELAX_MAX_TIME`` time units (a limit cycle never settles; a state
        ``~1e90`` after the learning diverged decays at rate 1 and would take
        longer). Returns ``(u, steps, reason, residual)``,
        ``u`` a tuple or None.
        """
        tol = self.config.tol
        W, c = self.W, self.B @ np.array(zt)
        n = self.config.n_hidden
        eye = np.eye(n)

        def F(u):
            return W @ self.g(u) + c - u

        def small(u, r):   # the fast path's criterion: sum|F(u)| <= tol (1 + sum|u + F(u)|)
            return float(np.sum(np.abs(r))) / (1.0 + float(np.sum(np.abs(u + r))))

        u = np.array(u0, dtype=float)
        r = F(u)
        h, t = 0.1, 0.0
        hold = 0              # steps left before Newton may be tried again (after an unstable or failed attempt)
        steps = 0
        while True:
            if not np.all(np.isfinite(r)):
                return None, steps, "non-finite state", math.nan
            res = small(u, r)
            if hold == 0 and res <= NEWTON_SWITCH:
                v, ok = self._newton(u, r, F, eye, small, tol)
                if ok and self._hurwitz(self._W, tuple(v.tolist())):
                    return tuple(v.tolist()), steps, None, small(v, F(v))
                if res <= tol and (not ok or np.sum(np.abs(v - u)) <= tol * (1.0 + np.sum(np.abs(u)))):
                    # The trajectory rests at an unstable equilibrium (a start exactly at one): it stays there.
                    return None, steps, "unstable equilibrium", res
                hold = 20
            if steps >= RELAX_MAX_STEPS or t >= RELAX_MAX_TIME:
                return None, steps, "not settled", res
            steps += 1
            hold = max(0, hold - 1)
            try:
                du = np.linalg.solve(eye - h * (W * self.g_prime(u)[None, :] - eye), h * r)
            except np.linalg.LinAlgError:
                h *= 0.25
                continue
            new = u + du
            rn = F(new)
            err = 0.5 * h * float(np.max(np.abs(rn - r)))
            scale = RELAX_RTOL * (1.0 + float(np.max(np.abs(u))))
            if not math.isfinite(err):
                h *= 0.25
                continue
            if err <= scale:
                u, r, t = new, rn, t + h
            # First-order step control, growth limited to 5x per step.
            h *= min(5.0, max(0.2, 0.9 * math.sqrt(scale / err))) if err > 0 else 5.0

    def _newton(self, u, r, F, eye, small, tol):
        """Newton's method on F(u) = 0 from ``u``; ``(v, converged)``; stops if the residual grows."""
        v, rv = u, r
        last = small(v, rv)
        for _ in range(NEWTON_MAX_ITER):
            if last <= tol:
                return v, True
            J = self.W * self.g_prime(v)[None, :] - eye
            try:
                dv = np.linalg.solve(J, -rv)
            except np.linalg.LinAlgError:
                return v, False
            v = v + dv
            rv = F(v)
            now = small(v, rv)
            if not (now < last):
                return v, bool(now <= tol)
            last = now
        return v, bool(last <= tol)

    def read(self, eq: Equilibrium) -> float:
        """The output (4.3) at the state's equilibrium: ``c^T u*`` (or ``c^T g(u*)``)."""
        return self._dot(self._c, eq._u if self.config.output == "state" else eq._g)

    def output(self, z, eq: Equilibrium) -> float:
        """Relax to the equilibrium for ``z`` and read (4.3); on failure, read the fallback."""
        return self.output_floats(tuple(z.tolist() if isinstance(z, np.ndarray) else map(float, z)), eq)

    __call__ = output

    def outputs(self, Z, eq: Equilibrium | None = None) -> np.ndarray:
        """Outputs for a sequence of inputs (rows of ``Z``), each relaxed from the previous one."""
        eq = self.equilibrium() if eq is None else eq
        Z = np.asarray(Z, dtype=float).reshape(-1, self.config.n_inputs)
        return np.array([self.output(z, eq) for z in Z.tolist()])

    # ------------------------------------------------------------------ gradient
    def hidden_sensitivity(self, eq: Equilibrium, form: str = "adjoint") -> tuple[np.ndarray, bool]:
        """``lambda = dy/d(B z)`` at ``eq``'s equilibrium: the solution of ``lambda = a + D W^T lambda``.

        ``a = c`` (``D c`` for ``output="sigmoid"``), ``D = diag g'(u*)``. Relaxed
        as a fixed point with the solver's tolerance and cap; where that does not
        converge (spectral radius of ``W D`` at or above 1), solved as the linear
        system ``(I - D W^T) lambda = a``. Returns ``(lambda, converged)``; not
        converged (singular or non-finite): ``lambda = a``.
        ``form="saturated"``: ``lambda = a`` (the ``D W^T`` term dropped).
        """
        lam, ok = self._sensitivity(eq, form)
        return np.array(lam), ok

    def _sensitivity(self, eq: Equilibrium, form: str) -> tuple[tuple, bool]:
        d = self._derivative(eq._u, self._f, self._k, self._s)
        c = self._c
        a = c if self.config.output == "state" else tuple([ci * di for ci, di in zip(c, d)])
        if form == "saturated":
            return a, True
        lam, _ = self._adjoint(self._W, a, d, self.config.tol, self.config.max_iter)
        if lam is not None:
            return lam, True
        # Spectral radius of W D >= 1 (an equilibrium from the relaxation): solve (I - D W^T) lambda = a.
        A = np.eye(self.config.n_hidden) - np.array(d)[:, None] * self.W.T
        try:
            lam = np.linalg.solve(A, np.array(a))
        except np.linalg.LinAlgError:
            return a, False
        return (tuple(lam.tolist()), True) if np.all(np.isfinite(lam)) else (a, False)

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
                "c": list(self._c), "W": list(map(list, self._W)), "B": list(map(list, self._B)),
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
    new = net._update(net._c, net._W, net._B, dc, g, eq._z, lam, lms.mu1 * e, lms.mu2 * e, lms.mu3 * e)
    if new is None:
        return False
    # Checked by the kernel (finite, within the bound): set directly, not through the validating setters.
    net._c, net._ca = new[0], None
    net._W, net._Wa = new[1], None
    if new[2] is not None:
        net._B, net._Ba = new[2], None
    return True
