"""The nets of the Chapter 4 examples and how one training is measured: Example 4.1's initial weights
(the ledger's ``dyn_init`` and ``static_init``), the two MSE readings per pass, the solver's counts."""
from __future__ import annotations

import numpy as np

from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import DynamicalLearner, IdentificationModel, StaticLearner, identify
from arm_networks.mlp import Mlp

from .readings import LEDGER


def dynamic_learner(n_inputs: int, n_hidden: int, mu, ledger=LEDGER, u0=None, **cfg) -> DynamicalLearner:
    """Example 4.1's start: ``W(0) = B(0) = I``, ``c(0) = 0.1`` (``u0``: the first relaxation start)."""
    c = ledger.value("dyn_init")["c"]
    lms_kw = {"hidden_error": cfg.pop("hidden_error")} if "hidden_error" in cfg else {}
    cfg.setdefault("gain", ledger.value("sigmoid_gain"))
    net = DynamicalNetwork.identity(DynamicalConfig(n_inputs, n_hidden, **cfg), c=[c] * n_hidden)
    return DynamicalLearner(net, LmsConfig(*mu, **lms_kw), **({} if u0 is None else {"u0": [u0] * n_hidden}))


def static_learner(n_inputs: int, n_hidden: int, lr: float, seed: int, ledger=LEDGER) -> StaticLearner:
    """Example 4.1's static net: weights and biases uniform in [0, 1] (seed ``seed``)."""
    ledger.value("static_init")
    rng = np.random.default_rng(seed)
    net = Mlp((n_inputs, n_hidden, 1), [rng.uniform(0, 1, (n_hidden, n_inputs)), rng.uniform(0, 1, (1, n_hidden))],
              [rng.uniform(0, 1, n_hidden), rng.uniform(0, 1, 1)])
    return StaticLearner(net, lr)


def counters(model: IdentificationModel) -> dict:
    """The equilibrium solver's counts of the model's dynamical nets."""
    out = {}
    for name, l in (("phi", model.phi), ("psi", model.psi)):
        if isinstance(l, DynamicalLearner):
            out[name] = {"solves": l.eq.solves, "failures": l.eq.failures, "max_iterations": l.eq.max_iterations,
                         "mean_iterations": l.eq.total_iterations / max(1, l.eq.solves - l.eq.failures)}
    return out


def curves(model: IdentificationModel, Y, U, passes: int) -> dict:
    """Both MSE readings of one training: frozen after each pass, and a-priori during it."""
    frozen, during = [], []
    for p in range(passes):
        c = identify(model, Y, U, passes=1, eval_each_pass=False)   # [frozen before the pass, during it]
        frozen.append(float(c[0]))
        during.append(float(c[1]))
    frozen.append(float(identify(model, Y, U, passes=0)[0]))
    return {"frozen": frozen, "a-priori": [frozen[0]] + during}
