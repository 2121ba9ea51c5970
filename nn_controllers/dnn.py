"""Decentralized indirect adaptive control with dynamical networks (Sec. 4.5, Tables 4.1-4.2).

One controller per joint i. The joint is identified as the relative-degree-one
SISO model (4.21)::

    y_i(k+1) = phi_i(Y, Y', U_phi) + psi_i(Y, Y', U_psi) u_i(k)

with the regressors of (4.21) (m1..m6 the delays of Table 4.1)::

    Y_phi  = [q(k) .. q(k-m1)],   Y'_phi = [q'(k) .. q'(k-m2)],   U_phi = [u(k-1) .. u(k-m3)]
    Y_psi  = [q(k) .. q(k-m4)],   Y'_psi = [q'(k) .. q'(k-m5)],   U_psi = [u(k-1) .. u(k-m6)]

(q, q' the joint's own position and velocity, u the effort actually applied:
``Observation.effort``), NN_phi_i and NN_psi_i two dynamical networks of
:mod:`.networks.dynamical` with the hidden nodes of Table 4.2, and the
indirect control law (4.20)::

    u_i(k) = [y_d,i(k+1) - phi^_i] / psi^_i

Readings (docs/decisions.md, "The dnn joint controller"):

* The output ``y`` is the joint *velocity*, as in Chapter 3: (4.21) is of
  relative degree one and includes the derivatives Y' (the continuous-plant
  form (4.15)-(4.16) with N = 2), and the velocity is the output of a robot
  joint that the torque reaches in one sample; the position's one-step
  inverse has the sampled zero at -1 (MRAC's docstring). Position tracking
  comes from the modified velocity reference (3.1),
  ``y_d(k+1) = q'_r(k+1) + c [q_r(k) - q(k)]``, ``c = position_gain``.
* Scaling. The nets see the regressors whitened over the training data
  (``z = T (x - mean)``, uncorrelated unit-variance components: the delayed
  samples q(k), q(k-1), ... are nearly collinear, and LMS on them crawled;
  stored with the weights), plus a constant input 1: (4.2) has no bias, and without one a net cannot give the constant part of phi
  (gravity). NN_phi gives the velocity change over one sample in units of
  ``s_y`` (its largest size in the training data) and NN_psi the input gain
  relative to ``psi_0``, a least-squares estimate of the mean input gain from
  the same data::

      phi^ = q'(k) + s_y f(z_phi),     psi^ = psi_0 (1 + p(z_psi))

  so an untrained NN_psi (c = 0) already has the right order of magnitude
  (psi ~ T / inertia ~ 1e-3). NN_phi learns from ``e_n = e / s_y``, NN_psi from
  ``u_n e_n`` with ``u_n = psi_0 u(k-1) / s_y``: the ``e(k)`` and
  ``u(k-1) e(k)`` of (4.13) in the nets' units.
* ``|psi^|`` is floored at ``psi_min`` with the known sign (positive: a torque
  accelerates its joint its way), as MRAC's ``b0_min``; every hit is counted
  (``floor_hits``).

Cost: about 21 us per joint and sample (CPU time, composite, bundled nets),
of which the two equilibrium solves are about 13 us (``make bench``).

Equilibria. Each net keeps its :class:`~.networks.dynamical.Equilibrium`; a
solve that does not converge keeps the last good equilibrium (the
documented fallback of the network) and is counted (``equilibrium_failures``
in the diagnostics, published on ``/<node>/status/values``); nothing is learnt from
it. A non-finite command is replaced by the last finite one (``held``), so a
non-finite effort never leaves :meth:`Dnn.step`.

On-line learning (``online_learning``, off by default: the dissertation uses
the trained networks on the arm): at every sample k the error
``e(k) = q'(k) - y^(k)`` of the prediction made at k-1 updates both nets by
one LMS step (4.8)-(4.11) with ``mu1``, ``mu2``, ``mu3`` (the static nets: one
back-propagation step of size ``static_lr``), the step the off-line training
(``arm_train_dnn``) repeats over the training data. With ``normalized_lms``
(default) the error is divided by ``1 + |z|^2`` of the net's input first
(normalized LMS). Measured on ``dnn_mismatch``: during control the whitened
inputs reach |z| ~ 50-100 (at most 3 on the training data), so plain LMS
with mu = 0.01 has ``mu |z|^2 >> 2`` and joint 3 ran into its end stop (even
at mu = 0.001); normalized, mu = 0.01 and 0.05 stayed stable on
dnn_mismatch, parabolic, composite and unknown_load (0.2 did not).
``docs/chapter4_arm_report.md`` has the probes.

The static baseline (``network = static``): the same model with NN_phi and
NN_psi the 3-layer MLPs of :mod:`.networks.mlp` (same inputs, same hidden
node counts, bipolar sigmoid, back-propagation), trained by the same command
on the same data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from stanford_arm_sim.dh import joint_names

from arm_interfaces.diagnostics import DnnDiagnostics

from .base import ControlOutput, Controller, control_output
from arm_networks.dynamical import DynamicalNetwork, LmsConfig, lms_update
from arm_networks.mlp import INPUT_CLIP, Mlp
from .params import param
from arm_interfaces.yaml_io import InputError, load_json

# DnnDiagnostics(phi, psi, prediction_error, desired_velocity, floored, floor_hits, equilibrium_failures,
# equilibrium_iterations, held, held_commands, command)
_RECORD = DnnDiagnostics.positional()

FORMAT = "nn_arm_control.dnn_weights"
VERSION = 1
# Table 4.1: (m1, m2, m3, m4, m5, m6) per joint; Table 4.2: hidden nodes of NN_phi_i and NN_psi_i.
TABLE_4_1 = ((2, 2, 0, 2, 2, 1), (2, 2, 0, 2, 2, 1), (3, 2, 0, 3, 2, 1))
TABLE_4_2 = ((2, 2), (2, 2), (3, 3))
NETWORKS = ("dynamic", "static")
DELAY_NAMES = ("m1", "m2", "m3", "m4", "m5", "m6")


@lru_cache(maxsize=1)      # package data: where it is does not change within a process
def default_weights_file() -> Path:
    """The bundled weights, written by ``arm_train_dnn``."""
    return Path(str(resources.files("nn_controllers") / "config" / "dnn_weights.json"))


@dataclass(frozen=True)
class Delays:
    """The delay parameters m1..m6 of (4.21) (Table 4.1)."""

    m1: int
    m2: int
    m3: int
    m4: int
    m5: int
    m6: int

    def __post_init__(self):
        for name in DELAY_NAMES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= 10:
                raise ValueError(f"delay {name} must be an integer in [0, 10], got {v!r}")

    @classmethod
    def of(cls, values) -> "Delays":
        values = list(values)
        if len(values) != 6:
            raise ValueError(f"six delays m1..m6, got {values!r}")
        return cls(*values)

    def as_tuple(self) -> tuple[int, ...]:
        return tuple(getattr(self, n) for n in DELAY_NAMES)

    @property
    def n_phi(self) -> int:
        """Inputs of NN_phi: the constant 1, m1 + 1 positions, m2 + 1 velocities, m3 efforts."""
        return 1 + (self.m1 + 1) + (self.m2 + 1) + self.m3

    @property
    def n_psi(self) -> int:
        return 1 + (self.m4 + 1) + (self.m5 + 1) + self.m6

    def phi_text(self) -> str:
        return f"1 + ({self.m1} + 1) + ({self.m2} + 1) + {self.m3} = {self.n_phi}"

    def psi_text(self) -> str:
        return f"1 + ({self.m4} + 1) + ({self.m5} + 1) + {self.m6} = {self.n_psi}"


class Regressors:
    """The joint's past samples and the net inputs of (4.21), scaled.

    ``push(q, v, u_prev)`` adds sample k (``u_prev`` = u(k-1), the effort
    applied over the last interval); before the first sample the history is
    filled with it (the arm at rest where it starts, no effort applied).
    """

    def __init__(self, delays: Delays, phi_scaling, psi_scaling):
        d = delays
        self.delays = d
        self.nq = max(d.m1, d.m4) + 1
        self.nv = max(d.m2, d.m5) + 1
        self.nu = max(d.m3, d.m6)
        self.q = [0.0] * self.nq          # q(k), q(k-1), ...
        self.v = [0.0] * self.nv
        self.u = [0.0] * self.nu          # u(k-1), u(k-2), ...
        self.started = False
        self.phi_offset, self.phi_map = (np.asarray(a, dtype=float) for a in phi_scaling)
        self.psi_offset, self.psi_map = (np.asarray(a, dtype=float) for a in psi_scaling)
        # Both nets' inputs in one product: z = M h - b, h = [q(k)..., q'(k)..., u(k-1)...] the whole
        # history; M = [T_phi S_phi; T_psi S_psi] (S picks each net's regressors), b = [T_phi o_phi; T_psi o_psi].
        n_h = self.nq + self.nv + self.nu

        def pick(nq, nv, nu):
            rows = [i for i in range(nq)] + [self.nq + i for i in range(nv)] + [self.nq + self.nv + i for i in range(nu)]
            S = np.zeros((len(rows), n_h))
            S[np.arange(len(rows)), rows] = 1.0
            return S

        S_phi, S_psi = pick(d.m1 + 1, d.m2 + 1, d.m3), pick(d.m4 + 1, d.m5 + 1, d.m6)
        self._map = np.vstack([self.phi_map @ S_phi, self.psi_map @ S_psi])
        self._bias = np.concatenate([self.phi_map @ self.phi_offset, self.psi_map @ self.psi_offset])
        self._split = d.n_phi - 1

    def push(self, q: float, v: float, u_prev: float) -> None:
        if not self.started:
            self.q = [q] * self.nq
            self.v = [v] * self.nv
            self.u = [u_prev] * self.nu
            self.started = True
            return
        self.q = [q] + self.q[:-1]
        self.v = [v] + self.v[:-1]
        if self.nu:
            self.u = [u_prev] + self.u[:-1]

    def raw_phi(self) -> list[float]:
        d = self.delays
        return self.q[:d.m1 + 1] + self.v[:d.m2 + 1] + self.u[:d.m3]

    def raw_psi(self) -> list[float]:
        d = self.delays
        return self.q[:d.m4 + 1] + self.v[:d.m5 + 1] + self.u[:d.m6]

    def inputs(self) -> tuple[list, list]:
        """(z_phi, z_psi) of the current sample: [1, whitened regressors] (``T (x - offset)`` of each
        net's regressors x, computed as ``T x - T offset``), as lists of floats."""
        z = (self._map.dot(self.q + self.v + self.u) - self._bias).tolist()
        n = self._split
        return [1.0] + z[:n], [1.0] + z[n:]


class _DynamicNet:
    """A dynamical network and its relaxation state; one LMS step (4.8)-(4.11) per call to learn.

    ``frozen`` (the controller's nets, :func:`joint_model`): until its first LMS step the net is the
    trained one and does not change, so it solves with the compiled frozen solve
    (:meth:`DynamicalNetwork.frozen_solver`), and from then on with the Python kernel on the weights
    as they are. Both give the same bits (:meth:`DynamicalNetwork.output_floats`). The training's
    nets learn from their second sample on and keep the Python kernel: a regeneration pays no numba
    start-up."""

    kind = "dynamic"

    def __init__(self, net: DynamicalNetwork, lms: LmsConfig, frozen: bool = False):
        self.net = net
        self.eq = net.equilibrium()
        self.lms = lms
        self._solve = net.frozen_solver() if frozen else net.output_floats

    def value(self, z) -> float:
        """The output (4.3) for ``z``, a list of floats (:meth:`Regressors.inputs`): the new equilibrium's,
        or the last good one's where the solve failed."""
        return self._solve(tuple(z), self.eq)

    def learn(self, z, y: float, err: float, scale: float = 1.0) -> None:
        """One LMS step (4.8)-(4.11) on the output error ``scale * err`` at the equilibrium of the last
        solve, which was for ``z`` (nothing is learnt if that solve failed)."""
        self._solve = self.net.output_floats         # the weights change: no longer frozen
        lms_update(self.net, self.eq, err * scale, self.lms)

    @property
    def failures(self) -> int:
        return self.eq.failures

    @property
    def iterations(self) -> int:
        return self.eq.iterations


class _StaticNet:
    """A 3-layer MLP (the static baseline): forward pass (3.22) and one back-propagation step (3.23)
    per call to learn, on the net's own weight arrays (the :class:`Mlp` is rebuilt by :attr:`net`)."""

    kind = "static"

    def __init__(self, net: Mlp, lr: float):
        if len(net.weights) != 2 or net.sizes[-1] != 1:
            raise ValueError(f"the static nets are 3-layer nets with one output, got sizes {net.sizes}")
        self._scaler = net.scaler
        self.w0, self.b0 = net.weights[0].copy(), net.biases[0].copy()
        self.w1, self.b1 = net.weights[1][0].copy(), float(net.biases[1][0])
        self.lr = lr
        self.failures = 0
        self.iterations = 0
        self._x = self._h = None

    @property
    def net(self) -> Mlp:
        sizes = (self.w0.shape[1], self.w0.shape[0], 1)
        return Mlp(sizes, [self.w0, self.w1[None, :]], [self.b0, np.array([self.b1])], self._scaler)

    def value(self, z) -> float:
        # Clipped as Mlp.activations does (INPUT_CLIP): any finite input gives a finite output.
        x = np.clip((np.asarray(z, dtype=float) - self._scaler.offset) / self._scaler.scale, -INPUT_CLIP, INPUT_CLIP)
        h = np.tanh(0.5 * (self.w0.dot(x) + self.b0))          # (3.22): 2 / (1 + exp(-a)) - 1
        self._x, self._h = x, h
        return float(self.w1.dot(h)) + self.b1

    def learn(self, z, y: float, err: float, scale: float = 1.0) -> None:
        """Back-propagation (3.23) of ``scale * err`` at the last evaluation (``z`` is its input)."""
        e = err * scale
        if not math.isfinite(e) or self._h is None:
            return
        x, h, lr = self._x, self._h, self.lr
        d_hidden = 0.5 * (1.0 - h * h) * (self.w1 * e)          # (3.32)-(3.33)
        w1 = self.w1 + (lr * e) * h
        w0 = self.w0 + lr * np.outer(d_hidden, x)
        b1 = self.b1 + lr * e
        b0 = self.b0 + lr * d_hidden
        if math.isfinite(w1.sum() + w0.sum() + b1 + b0.sum()):
            self.w0, self.b0, self.w1, self.b1 = w0, b0, w1, b1


@dataclass(slots=True)
class Prediction:
    """What the model said at sample k: phi^, psi^ (before the floor) and the net inputs."""

    phi: float
    psi: float
    f: float
    p: float
    z_phi: list
    z_psi: list


class JointModel:
    """The identification model (4.21)-(4.22) of one joint: regressors, NN_phi, NN_psi, scales.

    The same object is trained off line (``arm_train_dnn``) and used, and
    optionally trained on line, by :class:`Dnn`: both call :meth:`observe`,
    :meth:`learn` and :meth:`predict` in the same order on the same data.
    """

    def __init__(self, delays: Delays, phi, psi, scaling: dict):
        self.delays = delays
        self.phi_net, self.psi_net = phi, psi
        self.s_y = float(scaling["output_scale"])
        self.psi0 = float(scaling["psi_scale"])
        self.regressors = Regressors(delays, scaling["phi_inputs"], scaling["psi_inputs"])
        self.last: Prediction | None = None
        self.normalized = False     # normalized LMS (on-line): errors divided by 1 + |z|^2

    def observe(self, q: float, v: float, u_prev: float) -> None:
        self.regressors.push(q, v, u_prev)

    def learn(self, v: float, u_prev: float) -> float:
        """One LMS step on the error of the last prediction, ``e = v - (phi^ + psi^ u_prev)``; returns e.

        ``v`` = q'(k), ``u_prev`` = u(k-1) as applied. NN_phi learns from
        ``e / s_y``, NN_psi from ``(psi_0 u_prev / s_y) (e / s_y)`` (4.13)."""
        last = self.last
        if last is None:
            return 0.0
        e = v - (last.phi + last.psi * u_prev)
        if not math.isfinite(e):
            return e
        e_n = e / self.s_y
        e_phi = e_psi = e_n
        if self.normalized:
            e_phi = e_n / (1.0 + sum([x * x for x in last.z_phi]))
            e_psi = e_n / (1.0 + sum([x * x for x in last.z_psi]))
        self.phi_net.learn(last.z_phi, last.f, e_phi)
        self.psi_net.learn(last.z_psi, last.p, e_psi, self.psi0 * u_prev / self.s_y)
        return e

    def predict(self) -> Prediction:
        """phi^ and psi^ of (4.22) at the current sample (the nets relax from their last equilibria)."""
        z_phi, z_psi = self.regressors.inputs()
        f = self.phi_net.value(z_phi)
        p = self.psi_net.value(z_psi)
        v = self.regressors.v[0]
        self.last = Prediction(v + self.s_y * f, self.psi0 * (1.0 + p), f, p, z_phi, z_psi)
        return self.last

    @property
    def equilibrium_failures(self) -> int:
        return self.phi_net.failures + self.psi_net.failures

    @property
    def iterations(self) -> int:
        return self.phi_net.iterations + self.psi_net.iterations


# -- the weights file --------------------------------------------------------------------
class WeightsError(ValueError):
    """A weights file that cannot be used; the message names the file and what is wrong."""


def read_weights(path) -> dict:
    """The parsed weights document; WeightsError if missing, unreadable or not this format."""
    path = Path(path)
    if not path.exists():
        raise WeightsError(f"weights file {path}: no such file (regenerate the bundled one with arm_train_dnn)")
    try:
        doc = load_json(path, "weights file")
    except InputError as exc:
        raise WeightsError(str(exc)) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
        got = (doc.get("format"), doc.get("version")) if isinstance(doc, dict) else type(doc).__name__
        raise WeightsError(f"weights file {path}: not a {FORMAT} version {VERSION} file (got {got!r})")
    return doc


def _finite_vector(values, n: int, what: str) -> np.ndarray:
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {n} numbers") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be {n} finite numbers, got shape {a.shape}")
    return a


def joint_model(doc: dict, path, joint: str, delays: Delays, network: str, period: float,
                mu=(0.0, 0.0, 0.0), static_lr: float = 0.0) -> JointModel:
    """The model of ``joint`` from a weights document; WeightsError naming the file and the mismatch."""
    where = f"weights file {path}"
    trained_at = doc.get("period")
    if not isinstance(trained_at, (int, float)) or abs(trained_at - period) > 1e-12:
        raise WeightsError(f"{where}: trained at T = {trained_at!r} s, the controller runs at T = {period} s")
    entry = (doc.get("joints") or {}).get(joint)
    if not isinstance(entry, dict):
        raise WeightsError(f"{where}: no networks for {joint} (it has {', '.join(doc.get('joints') or {}) or 'none'})")
    try:
        filed = Delays.of(entry.get("delays", ()))
    except (TypeError, ValueError) as exc:
        raise WeightsError(f"{where}: {joint}: bad delays: {exc}") from None
    if filed != delays:
        raise WeightsError(f"{where}: {joint} was trained with delays (m1..m6) = {filed.as_tuple()}, "
                           f"the controller has {delays.as_tuple()}")
    nets = entry.get(network)
    if not isinstance(nets, dict):
        raise WeightsError(f"{where}: {joint} has no {network} networks")
    try:
        if network == "dynamic":
            lms = LmsConfig(*mu)
            phi = DynamicalNetwork.from_dict(nets.get("phi"))
            psi = DynamicalNetwork.from_dict(nets.get("psi"))
            n_phi, n_psi = phi.config.n_inputs, psi.config.n_inputs
        else:
            phi, psi = Mlp.from_dict(nets.get("phi")), Mlp.from_dict(nets.get("psi"))
            n_phi, n_psi = phi.sizes[0], psi.sizes[0]
            if phi.sizes[-1] != 1 or psi.sizes[-1] != 1:
                raise ValueError(f"the static nets must have one output, got sizes {phi.sizes} and {psi.sizes}")
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise WeightsError(f"{where}: {joint}: malformed {network} network: {exc}") from None
    if n_phi != delays.n_phi:
        raise WeightsError(f"{where}: {joint}: NN_phi has {n_phi} inputs, the delays (m1, m2, m3) = "
                           f"{delays.as_tuple()[:3]} need {delays.phi_text()}")
    if n_psi != delays.n_psi:
        raise WeightsError(f"{where}: {joint}: NN_psi has {n_psi} inputs, the delays (m4, m5, m6) = "
                           f"{delays.as_tuple()[3:]} need {delays.psi_text()}")
    scaling = entry.get("scaling")
    try:
        if not isinstance(scaling, dict):
            raise ValueError("missing")
        s_y, psi0 = float(scaling["output_scale"]), float(scaling["psi_scale"])
        if not (math.isfinite(s_y) and s_y > 0 and math.isfinite(psi0) and psi0 > 0):
            raise ValueError(f"output_scale and psi_scale must be positive, got {s_y!r}, {psi0!r}")
        clean = {"output_scale": s_y, "psi_scale": psi0}
        for key, n in (("phi_inputs", delays.n_phi - 1), ("psi_inputs", delays.n_psi - 1)):
            block = scaling[key]
            offset = _finite_vector(block["offset"], n, f"{key} offset")
            transform = _finite_vector(np.ravel(block["transform"]), n * n, f"{key} transform").reshape(n, n)
            clean[key] = (offset, transform)
    except (ValueError, TypeError, KeyError) as exc:
        raise WeightsError(f"{where}: {joint}: bad input/output scaling: {exc}") from None
    if network == "dynamic":
        return JointModel(delays, _DynamicNet(phi, lms, frozen=True), _DynamicNet(psi, lms, frozen=True), clean)
    return JointModel(delays, _StaticNet(phi, static_lr), _StaticNet(psi, static_lr), clean)


# -- the controller -------------------------------------------------------------------------
@dataclass(frozen=True)
class DnnConfig:
    weights_file: str = param("", "trained networks (JSON written by arm_train_dnn); empty: the bundled "
                              "nn_controllers/config/dnn_weights.json", read_only=True)
    network: str = param("dynamic", "which trained nets identify phi and psi: dynamic (Sec. 4.2) or static "
                         "(the 3-layer MLP baseline)", choices=NETWORKS, read_only=True)
    online_learning: bool = param(False, "keep learning during control: one LMS step (4.8)-(4.11) per sample on "
                                  "the prediction error e(k), NN_psi on u(k-1) e(k) (4.13)")
    normalized_lms: bool = param(True, "divide the on-line learning error by 1 + |z|^2 (normalized LMS): "
                                 "during control the whitened inputs leave the training range (|z| up to ~100 "
                                 "against <= 3) and a fixed step diverges")
    mu1: float = param(0.01, "on-line LMS step of the output weights c (4.8)", 0.0, 10.0)
    mu2: float = param(0.01, "on-line LMS step of the recurrent weights W (4.9)", 0.0, 10.0)
    mu3: float = param(0.01, "on-line LMS step of the input weights B (4.10)", 0.0, 10.0)
    static_lr: float = param(0.01, "on-line back-propagation step of the static nets (network = static)",
                             0.0, 10.0)
    psi_min: float = param(5e-4, "floor of psi^ in (4.20), sign kept positive ((rad/s)/(N m) per sample; "
                           "5e-4 = T / 20 kg m^2)", 1e-9, 1.0)
    position_gain: float = param(34.0, "c of the velocity reference (3.1) in 1/s: y_d(k+1) = q'_r(k+1) + "
                                 "c (q_r(k) - q(k))", 0.0, 1000.0)
    m1: int = param(-1, "delay m1 of (4.21): NN_phi sees q(k) .. q(k-m1); -1: Table 4.1's value for the joint",
                    -1, 10, read_only=True)
    m2: int = param(-1, "delay m2: NN_phi sees q'(k) .. q'(k-m2) (-1: Table 4.1)", -1, 10, read_only=True)
    m3: int = param(-1, "delay m3: NN_phi sees u(k-1) .. u(k-m3) (-1: Table 4.1)", -1, 10, read_only=True)
    m4: int = param(-1, "delay m4: NN_psi sees q(k) .. q(k-m4) (-1: Table 4.1)", -1, 10, read_only=True)
    m5: int = param(-1, "delay m5: NN_psi sees q'(k) .. q'(k-m5) (-1: Table 4.1)", -1, 10, read_only=True)
    m6: int = param(-1, "delay m6: NN_psi sees u(k-1) .. u(k-m6) (-1: Table 4.1)", -1, 10, read_only=True)

    def delays(self, joint: int) -> Delays:
        """m1..m6 for joint index ``joint`` (0-based): the given ones, Table 4.1's where -1."""
        table = TABLE_4_1[joint] if joint < len(TABLE_4_1) else TABLE_4_1[-1]
        return Delays(*(t if v < 0 else v for v, t in zip((self.m1, self.m2, self.m3, self.m4, self.m5, self.m6),
                                                            table)))

    def weights_path(self) -> Path:
        return default_weights_file() if not self.weights_file else Path(self.weights_file)


class Dnn(Controller):
    """The indirect adaptive control (4.20) of one joint on its identified model (4.21).

    State: the joint model (regressor history, the two nets and their
    equilibria; on-line learning changes the nets' weights), the floor hits,
    the held commands and the last finite command.
    """

    name = "dnn"
    config_type = DnnConfig
    diagnostics_type = DnnDiagnostics

    def __init__(self, config, joints, n_joints, period):
        super().__init__(config, joints, n_joints, period)
        self.joint_name = joint_names(n_joints)[self.joints[0]]
        self.path = config.weights_path()
        self.document = read_weights(self.path)
        self._build()   # checks the file against the delays now: a bad file stops the node at start-up

    def _build(self) -> None:
        c = self.config
        self.model = joint_model(self.document, self.path, self.joint_name, c.delays(self.joints[0]), c.network,
                                 self.period, (c.mu1, c.mu2, c.mu3), c.static_lr)
        self.model.normalized = c.normalized_lms

    def reconfigure(self, config) -> None:
        super().reconfigure(config)
        if not hasattr(self, "model"):
            return
        self.model.normalized = config.normalized_lms
        lms = LmsConfig(config.mu1, config.mu2, config.mu3)
        for net in (self.model.phi_net, self.model.psi_net):
            if net.kind == "dynamic":
                net.lms = lms
            else:
                net.lr = config.static_lr

    def reset(self, obs) -> None:
        self._build()    # the trained weights, fresh equilibria and history
        self.floor_hits = 0
        self.held_commands = 0
        self.last_command = 0.0
        self.learning_steps = 0

    def step(self, obs) -> ControlOutput:
        c = self.config
        i = self.joints[0]
        model = self.model
        q, v, u_prev = float(obs.position[i]), float(obs.velocity[i]), float(obs.effort[i])
        model.observe(q, v, u_prev)
        e = 0.0
        if c.online_learning and model.last is not None:
            e = model.learn(v, u_prev)
            self.learning_steps += 1
        elif model.last is not None:
            e = v - (model.last.phi + model.last.psi * u_prev)
        pred = model.predict()
        target = float(obs.reference_next.velocity[i]) + c.position_gain * (
            float(obs.reference.position[i]) - q)                                      # (3.1)
        psi = pred.psi
        floored = not psi >= c.psi_min        # NaN counts as a hit: the floor is used instead
        if floored:
            self.floor_hits += 1
            psi = c.psi_min
        u = (target - pred.phi) / psi                                                  # (4.20)
        held = not math.isfinite(u)
        if held:
            self.held_commands += 1
            u = self.last_command
        else:
            self.last_command = u
        diagnostics = _RECORD(pred.phi if math.isfinite(pred.phi) else 0.0,
                              pred.psi if math.isfinite(pred.psi) else 0.0,
                              e if math.isfinite(e) else 0.0,
                              target if math.isfinite(target) else 0.0,
                              floored, self.floor_hits, model.equilibrium_failures, model.iterations,
                              held, self.held_commands, u)
        return control_output(np.array([u]), diagnostics)
