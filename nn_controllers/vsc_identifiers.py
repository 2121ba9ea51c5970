"""NN_a and NN_b of Sec. 5.5.1: the joint subsystem (5.21) identified by Chapter 4's dynamical networks.

(5.28) per joint i: ``a^p_i`` and ``b^p_i`` are the outputs of two dynamical
networks (:mod:`.networks.dynamical`, (4.2)-(4.5)) in the identification model
of Chapter 4 (:class:`.networks.identification.IdentificationModel`, (4.12)-(4.13))::

    y''_i(k) = a^p_i(Y_k) + b^p_i(Y_k) u_i(k)

with the sampled acceleration ``y''_i(k) = (y'_i(k+1) - y'_i(k)) / T`` as the
model's output (so ``a^p = phi^``, ``b^p = psi^``, no amplification by 1/T or
1/T^2 of a predicted position) and the regressors of Table 4.1
``(m1 .. m6) = (2, 2, 0, 2, 2, 1)`` on the joint's own position and velocity:
NN_a sees ``y(k..k-2), y'(k..k-2)``, NN_b the same and ``u(k-1)``. Hidden
nodes 2, 2, 3 (Table 4.2). The torque enters in units of its RMS over the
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
from importlib import resources
from pathlib import Path

import numpy as np

from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import DynamicalLearner, IdentificationModel, Regressor
from arm_interfaces.yaml_io import load_json

FORMAT = "nn_arm_control.vsc_nn_ab"
BUNDLED_FILE = "vsc_nn_ab.json"
TABLE_4_1 = (2, 2, 0, 2, 2, 1)
HIDDEN = (2, 2, 3)


def regressors() -> tuple[Regressor, Regressor]:
    """(NN_a, NN_b) regressors: output column y'' unused as input, then y and y' with Table 4.1's delays."""
    m1, m2, m3, m4, m5, m6 = TABLE_4_1
    return Regressor((-1, m1, m2), m3), Regressor((-1, m4, m5), m6)


def network_config(n_inputs: int, hidden: int) -> DynamicalConfig:
    # The bipolar sigmoid of gain 1 (the MLP's): the scan's steep arctan saturates at |u| > 0.05,
    # far below the positions and velocities these nets see.
    return DynamicalConfig(n_inputs, hidden, sigmoid="bipolar", gain=1.0)


def build_model(net_a: DynamicalNetwork, net_b: DynamicalNetwork, lms: LmsConfig | None = None,
                b_min: float = 1e-3) -> IdentificationModel:
    ra, rb = regressors()
    lms = lms or LmsConfig(0.0, 0.0, 0.0)
    return IdentificationModel(ra, rb, DynamicalLearner(net_a, lms), DynamicalLearner(net_b, lms), psi_min=b_min)


class JointIdentifier:
    """NN_a, NN_b of one joint in the loop: regressor history, evaluation, the last command."""

    def __init__(self, net_a: DynamicalNetwork, net_b: DynamicalNetwork, u_scale: float, period: float):
        self.net_a, self.net_b = net_a, net_b
        self.u_scale, self.period = float(u_scale), period
        self.model = build_model(net_a.copy(), net_b.copy())
        self._v = None

    def reset(self, q: float, v: float) -> None:
        self.model = build_model(self.net_a.copy(), self.net_b.copy())
        self.model.reset([0.0, q, v])
        self._v = v

    def terms(self, q: float, v: float) -> tuple[float, float]:
        """``(a^p, b^p)`` at sample k (after :meth:`reset` at the first sample)."""
        if self._v is None:
            self.reset(q, v)
        else:
            self.model.observe([(v - self._v) / self.period, q, v], learn=False)
            self._v = v
        phi, psi = self.model.evaluate()
        return float(phi), float(psi) / self.u_scale

    def applied(self, u: float) -> None:
        """The command of sample k, in the nets' torque unit, for the next regressor."""
        self.model.apply(u / self.u_scale if math.isfinite(u) else 0.0)


def bundled_path() -> Path:
    return Path(str(resources.files("nn_controllers").joinpath("config", BUNDLED_FILE)))


def render(nets: dict, meta: dict) -> str:
    doc = {"format": FORMAT, "version": 1, "table_4_1": list(TABLE_4_1), "meta": meta,
           "joints": {j: {"nn_a": a.to_dict(), "nn_b": b.to_dict(), "u_scale": s}
                      for j, (a, b, s) in sorted(nets.items())}}
    return json.dumps(doc, indent=1, sort_keys=True) + "\n"


def load_identifiers(path=None) -> dict[str, tuple[DynamicalNetwork, DynamicalNetwork, float]]:
    p = bundled_path() if path in (None, "") else Path(path)
    try:
        doc = load_json(p, "NN_a/NN_b weights file")
    except ValueError as exc:
        raise ValueError(f"cannot read NN_a/NN_b weights {p}: {exc}") from None
    if doc.get("format") != FORMAT:
        raise ValueError(f"{p} is not an NN_a/NN_b weight file (format {FORMAT})")
    return {j: (DynamicalNetwork.from_dict(d["nn_a"]), DynamicalNetwork.from_dict(d["nn_b"]), float(d["u_scale"]))
            for j, d in doc["joints"].items()}


def initial_networks(joint: int, seed: int) -> tuple[DynamicalNetwork, DynamicalNetwork]:
    """W = 0, B uniform in [-0.5, 0.5] from the seed, c = 0 for NN_a and 1 for NN_b (b^p > 0 from the start)."""
    ra, rb = regressors()
    n = HIDDEN[joint]
    rng = np.random.default_rng(seed + joint)
    a = DynamicalNetwork(network_config(ra.n_inputs, n), np.zeros(n), np.zeros((n, n)),
                         rng.uniform(-0.5, 0.5, (n, ra.n_inputs)))
    b = DynamicalNetwork(network_config(rb.n_inputs, n), np.ones(n), np.zeros((n, n)),
                         rng.uniform(-0.5, 0.5, (n, rb.n_inputs)))
    return a, b
