"""NN_a and NN_b of Sec. 5.5.1: the joint subsystem (5.21) identified by Chapter 4's dynamical networks.

(5.28) per joint i: ``a^p_i`` and ``b^p_i`` are the outputs of two dynamical
networks (:mod:`.networks.dynamical`, (4.2)-(4.5)) in the identification model
of Chapter 4 (:class:`.networks.identification.IdentificationModel`, (4.12)-(4.13))::

    y''_i(k) = a^p_i(Y_k) + b^p_i(Y_k) u_i(k)

with the sampled acceleration ``y''_i(k) = (y'_i(k+1) - y'_i(k)) / T`` as the
model's output (so ``a^p = phi^``, ``b^p = psi^``, no amplification by 1/T or
1/T^2 of a predicted position). What the nets see (``inputs``):

- ``all`` (the text's): (5.21) writes ``a^p_i(y_i1, y_i2, y_j1, y_j2)`` and
  ``b^p_i(y_i1, y_j1)``, and (5.28) feeds the nets ``Y_ai, Y'_ai, Y_bi`` built
  from ``y(k) = [y_1(k) .. y_n(k)]^T``, every joint. NN_a sees every joint's
  ``y(k..k-m1), y'(k..k-m2)``, NN_b every joint's ``y(k..k-m3)`` (positions
  only), with the delays Table 4.1 gives NN_phi's y, y' and NN_psi's y
  (m1 = m2 = m3 = 2; the scan gives none for Chapter 5).
- ``own`` (an alternative): Table 4.1's ``(m1 .. m6) = (2, 2, 0, 2, 2, 1)`` on the
  joint's own position and velocity: NN_a sees ``y(k..k-2), y'(k..k-2)``, NN_b
  the same and ``u(k-1)``.

Hidden nodes 2, 2, 3 (Table 4.2). The torque enters in units of its RMS over the
training data (``u_scale``, per joint, stored with the weights): the LMS step
of NN_b is ``u e``, and with torques of tens of N m a step size that suits
NN_a makes NN_b diverge (measured: the weights overflowed within one pass).
So ``b^p = psi^ / u_scale``.

Training data (Sec. 5.5.1, Fig. 5.7): computed torque (10 % inertia error)
along the 4 s reference ``vsc_identification`` (sin(10t/3), sin(20t/3),
sin(10t)) at T = 0.01 s; series-parallel LMS (4.7)-(4.11) over ``passes``
passes (:func:`.networks.identification.identify`), deterministic from the
seed. The nets are frozen during control.
"""
from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import DynamicalLearner, IdentificationModel, Regressor
from arm_interfaces.yaml_io import MAX_JSON_BYTES, load_json_text, read_text

FORMAT = "nn_arm_control.vsc_nn_ab"
INPUTS = ("all", "own")
BUNDLED_FILES = {"all": "vsc_nn_ab.json", "own": "vsc_nn_ab_own.json"}
TABLE_4_1 = (2, 2, 0, 2, 2, 1)
HIDDEN = (2, 2, 3)
N_JOINTS = 3


def _check(inputs: str) -> None:
    if inputs not in INPUTS:
        raise ValueError(f"identifier inputs must be one of {', '.join(INPUTS)}, got {inputs!r}")


def regressors(inputs: str = "all", n_joints: int = N_JOINTS) -> tuple[Regressor, Regressor]:
    """(NN_a, NN_b) regressors over the sample of :func:`sample`: y'' (the output, unused as input), then
    y and y' (``own``: the joint's; ``all``: every joint's positions, then every joint's velocities)."""
    _check(inputs)
    m1, m2, m3, m4, m5, m6 = TABLE_4_1
    if inputs == "own":
        return Regressor((-1, m1, m2), m3), Regressor((-1, m4, m5), m6)
    n = n_joints
    return Regressor((-1,) + (m1,) * n + (m2,) * n, 0), Regressor((-1,) + (m4,) * n + (-1,) * n, 0)


def sample(acc: float, position, velocity, joint: int, inputs: str = "all") -> list[float]:
    """One sample of the identification model's output vector: joint ``joint``'s acceleration, then the
    positions and velocities the regressors of ``inputs`` draw on."""
    if inputs == "own":
        return [float(acc), float(position[joint]), float(velocity[joint])]
    return [float(acc), *map(float, position), *map(float, velocity)]


def network_config(n_inputs: int, hidden: int) -> DynamicalConfig:
    # The bipolar sigmoid of gain 1 (the MLP's): the scan's steep arctan saturates at |u| > 0.05,
    # far below the positions and velocities these nets see.
    return DynamicalConfig(n_inputs, hidden, sigmoid="bipolar", gain=1.0)


def build_model(net_a: DynamicalNetwork, net_b: DynamicalNetwork, lms: LmsConfig | None = None,
                b_min: float = 1e-3, inputs: str = "all") -> IdentificationModel:
    ra, rb = regressors(inputs)
    lms = lms or LmsConfig(0.0, 0.0, 0.0)
    return IdentificationModel(ra, rb, DynamicalLearner(net_a, lms), DynamicalLearner(net_b, lms), psi_min=b_min)


def _shift_source(reg: Regressor, inputs: str, joint: int, n_joints: int) -> str:
    """Source of ``shift(z, q, v, u)``: a net's input at sample k from its input at k-1 (``z``), the
    arm's positions ``q`` and velocities ``v`` at k (lists of floats) and the past commands ``u``
    (newest first), the vector :meth:`IdentificationModel.regressors` builds from its history
    (each signal's samples newest first, positions before velocities, then ``u(k-1) ..``); and of
    ``fill(q, v, u)``, the input after a reset (every past sample equal to the present one)."""
    signals = ([f"q[{joint}]", f"v[{joint}]"] if inputs == "own"
               else [f"q[{i}]" for i in range(n_joints)] + [f"v[{i}]" for i in range(n_joints)])
    if reg.y[0] != -1 or len(reg.y) != 1 + len(signals):
        raise ValueError(f"regressor {reg} does not fit the identifier's sample (y'', then {', '.join(signals)})")
    shifted, filled, at = [], [], 0
    for now, m in zip(signals, reg.y[1:]):      # reg.y[0] is y'' (the model's output): never an input
        if m < 0:
            continue
        shifted += [now] + [f"z[{at + d}]" for d in range(m)]
        filled += [now] * (m + 1)
        at += m + 1
    tail = [f"u[{d}]" for d in range(reg.u)]
    return (f"def shift(z, q, v, u):\n    return ({', '.join(shifted + tail)},)\n"
            f"def fill(q, v, u):\n    return ({', '.join(filled + tail)},)\n")


@lru_cache(maxsize=None)
def _shifts(reg: Regressor, inputs: str, joint: int, n_joints: int):
    """The compiled :func:`_shift_source` (pure functions, one per layout and process)."""
    scope: dict = {}
    exec(compile(_shift_source(reg, inputs, joint, n_joints), f"<identifier inputs {inputs} joint {joint}>",
                 "exec"), scope)
    return scope["shift"], scope["fill"]


class JointIdentifier:
    """NN_a, NN_b of one joint in the loop: regressor history, evaluation, the last command.

    Frozen nets (no learning in the loop), so no prediction error is formed: each net's input is
    kept as a tuple of floats and shifted per sample by generated code (:func:`_shift_source`), the
    vector :class:`.networks.identification.IdentificationModel` builds from its history (tested
    against it), and the nets are evaluated on it with their own relaxation states."""

    def __init__(self, net_a: DynamicalNetwork, net_b: DynamicalNetwork, u_scale: float, period: float,
                 joint: int, inputs: str = "all"):
        _check(inputs)
        # Copies: the caller's nets may change later (train_vsc learns on its own); these never do.
        self.net_a, self.net_b = net_a.copy(), net_b.copy()
        self.u_scale, self.period = float(u_scale), period
        self.joint, self.inputs = joint, inputs
        ra, rb = regressors(inputs)
        for name, reg, net in (("a", ra, self.net_a), ("b", rb, self.net_b)):
            if net.config.n_inputs != reg.n_inputs:
                raise ValueError(f"NN_{name} has {net.config.n_inputs} inputs, its delays {reg} give {reg.n_inputs}")
        self._shift_a, self._fill_a = _shifts(ra, inputs, joint, N_JOINTS)
        self._shift_b, self._fill_b = _shifts(rb, inputs, joint, N_JOINTS)
        self._n_u = max(ra.u, rb.u, 1)
        # The nets never change here: their weights compiled into the solve (DynamicalNetwork.frozen_solver).
        self._solve_a, self._solve_b = self.net_a.frozen_solver(), self.net_b.frozen_solver()
        self._z = None

    def reset(self, position, velocity) -> None:
        """Start at the arm's state (every joint's position and velocity)."""
        q, v = list(map(float, position)), list(map(float, velocity))
        self._eq_a, self._eq_b = self.net_a.equilibrium(), self.net_b.equilibrium()
        self._u = (0.0,) * self._n_u
        self._z = (self._fill_a(q, v, self._u), self._fill_b(q, v, self._u))

    def terms(self, position, velocity) -> tuple[float, float]:
        """``(a^p, b^p)`` at sample k from the arm's state (after :meth:`reset` at the first sample)."""
        if self._z is None:
            self.reset(position, velocity)
            za, zb = self._z
        else:
            q = position.tolist() if isinstance(position, np.ndarray) else list(map(float, position))
            v = velocity.tolist() if isinstance(velocity, np.ndarray) else list(map(float, velocity))
            za, zb = self._z
            za, zb = self._shift_a(za, q, v, self._u), self._shift_b(zb, q, v, self._u)
            self._z = (za, zb)
        return self._solve_a(za, self._eq_a), self._solve_b(zb, self._eq_b) / self.u_scale

    def applied(self, u: float) -> None:
        """The command of sample k, in the nets' torque unit, for the next regressor."""
        self._u = (float(u / self.u_scale if math.isfinite(u) else 0.0),) + self._u[:-1]


@lru_cache(maxsize=None)   # package data (a refused name raises, and is not remembered)
def bundled_path(inputs: str = "all") -> Path:
    _check(inputs)
    return Path(str(resources.files("nn_controllers").joinpath("config", BUNDLED_FILES[inputs])))


def render(nets: dict, meta: dict) -> str:
    doc = {"format": FORMAT, "version": 1, "table_4_1": list(TABLE_4_1), "meta": meta,
           "joints": {j: {"nn_a": a.to_dict(), "nn_b": b.to_dict(), "u_scale": s}
                      for j, (a, b, s) in sorted(nets.items())}}
    return json.dumps(doc, indent=1, sort_keys=True) + "\n"


def load_identifiers(path=None, inputs: str = "all") -> dict[str, tuple[DynamicalNetwork, DynamicalNetwork, float]]:
    """``{joint: (NN_a, NN_b, u_scale)}`` of a weight file (None or "": the bundled one for ``inputs``), which
    must have been trained on ``inputs`` (its ``meta``). The file is read every time; the nets of a text
    already read are copies of the ones built from it then (:data:`_BUILT`)."""
    p = bundled_path(inputs) if path in (None, "") else Path(path)
    try:
        text = read_text(p, "NN_a/NN_b weights file", MAX_JSON_BYTES)
    except ValueError as exc:
        raise ValueError(f"cannot read NN_a/NN_b weights {p}: {exc}") from None
    built = _BUILT.get((text, inputs))
    if built is None:
        built = _build_identifiers(p, text, inputs)
        if len(_BUILT) >= 16:
            _BUILT.clear()
        _BUILT[(text, inputs)] = built
    return {j: (a.copy(), b.copy(), s) for j, (a, b, s) in built.items()}


# The nets built from a weight file's text (and the inputs asked for), per process: a sweep builds each
# run's controllers anew, and building the nets from the JSON was most of the law's set-up. Only ever
# handed out as copies (DynamicalNetwork.copy shares the immutable weight tuples), so never changed.
_BUILT: dict[tuple[str, str], dict] = {}


def _build_identifiers(p: Path, text: str, inputs: str) -> dict:
    try:
        doc = load_json_text(text, f"NN_a/NN_b weights file {p}")
    except ValueError as exc:
        raise ValueError(f"cannot read NN_a/NN_b weights {p}: {exc}") from None
    if doc.get("format") != FORMAT:
        raise ValueError(f"{p} is not an NN_a/NN_b weight file (format {FORMAT})")
    trained = doc.get("meta", {}).get("inputs")
    if trained != inputs:
        raise ValueError(f"NN_a/NN_b weights {p} see {trained!r} joint inputs, the law asks for {inputs!r}")
    return {j: (DynamicalNetwork.from_dict(d["nn_a"]), DynamicalNetwork.from_dict(d["nn_b"]), float(d["u_scale"]))
            for j, d in doc["joints"].items()}


def initial_networks(joint: int, seed: int, inputs: str = "all") -> tuple[DynamicalNetwork, DynamicalNetwork]:
    """W = 0, B uniform in [-0.5, 0.5] from the seed, c = 0 for NN_a and 1 for NN_b (b^p > 0 from the start)."""
    ra, rb = regressors(inputs)
    n = HIDDEN[joint]
    rng = np.random.default_rng(seed + joint)
    a = DynamicalNetwork(network_config(ra.n_inputs, n), np.zeros(n), np.zeros((n, n)),
                         rng.uniform(-0.5, 0.5, (n, ra.n_inputs)))
    b = DynamicalNetwork(network_config(rb.n_inputs, n), np.ones(n), np.zeros((n, n)),
                         rng.uniform(-0.5, 0.5, (n, rb.n_inputs)))
    return a, b
