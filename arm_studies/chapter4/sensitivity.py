"""Readings, baselines and sensitivities of the Chapter 4 examples as study runs (issue 23).

* **Baselines for every MSE threshold** (:func:`baselines`): the trivial predictor ``y^(k+1) = y(k)``
  and the least-squares linear model of the same structure as the net model (4.13),
  ``y^(k+1) = phi^ + psi^ u(k)`` with ``phi^`` and ``psi^`` affine in the nets' regressors (``psi^``
  fixed where the nets' is, Example 4.1's ``psi = 1.0``), under both MSE readings of the page:
  *frozen* (the batch least-squares fit) and *a-priori* (recursive least squares, from zero, over the
  passes). The trivial predictor learns nothing: both readings are one number.
* **Sensitivities that decide verdicts**: Example 4.4's settled pass over thresholds and caps
  (:func:`settled_table`, from one run to the largest cap: the cap only ends the look), and the start
  state of the dynamical nets' relaxation, ``u(0) = 0`` against ``1e-6`` (:data:`START_STATES`).

:func:`run_41` and :func:`run_44` run the examples under a reading of ``r_k`` (and of Example 4.1's
input); the nets, their initial weights and step sizes are the study's (:mod:`.runs`).
"""
from __future__ import annotations

import numpy as np

from arm_networks.identification import FixedLearner, IdentificationModel, Regressor, identify

from . import inputs as I
from .nets import dynamic_learner
from .readings import LEDGER
from .runs import identify_44, learners_44, settled_pass

START_STATES = {f"u(0) = {u0:g}": u0 for u0 in LEDGER["start_states"].value}
SETTLE_THRESHOLDS = LEDGER["settle_thresholds"].value
SETTLE_CAPS = LEDGER["settle_caps"].value


def _rows(y: np.ndarray, u: np.ndarray, delay: int):
    """Regressors ``[y(k), .., y(k - delay)]``, inputs ``u(k)`` and targets ``y(k+1)`` for the samples the
    identification predicts (``k = warmup .. K-2``, warmup = max(delay, 1), as :func:`identify`)."""
    k0 = max(delay, 1)
    ks = np.arange(k0, len(u) - 1)
    Z = np.stack([y[ks - d] for d in range(delay + 1)], axis=1)
    return Z, u[ks], y[ks + 1]


def baselines(y: np.ndarray, u: np.ndarray, delay: int, psi_fixed: float | None = None, passes: int = 2,
              p0: float = 1e6) -> dict:
    """MSE of the trivial and the least-squares linear predictors on the record (the page's MSE).

    ``delay``: the nets' regressor ``y(k) .. y(k - delay)``. Linear model: ``phi^ = a^T [1, z]``,
    ``psi^ = psi_fixed`` or ``b^T [1, z]``. ``frozen``: the batch least-squares fit evaluated on the
    record (the best such model at the end of any pass); ``a-priori``: per pass, the mean squared
    a-priori error of recursive least squares (``theta(0) = 0``, ``P(0) = p0 I``, no forgetting)
    continued over ``passes`` passes of the record.
    """
    Z, uk, target = _rows(np.asarray(y, float), np.asarray(u, float), delay)
    ones = np.ones((len(uk), 1))
    phi = np.hstack([ones, Z])
    if psi_fixed is None:
        X, t = np.hstack([phi, phi * uk[:, None]]), target
    else:
        X, t = phi, target - psi_fixed * uk
    trivial = float(np.mean((target - Z[:, 0]) ** 2))
    theta = np.linalg.lstsq(X, t, rcond=None)[0]
    frozen = float(np.mean((t - X @ theta) ** 2))
    th = np.zeros(X.shape[1])
    P = p0 * np.eye(X.shape[1])
    during = []
    for _ in range(passes):
        sq = 0.0
        for x, tk in zip(X, t):
            e = tk - x @ th
            sq += e * e
            Px = P @ x
            gain = Px / (1.0 + x @ Px)
            th = th + gain * e
            P = P - np.outer(gain, Px)
        during.append(float(sq / len(t)))
    return {"repeat_last": trivial, "least_squares": {"frozen": frozen, "a-priori": during},
            "n_parameters": int(X.shape[1])}


def run_41(gain: float, reading: str = "pi k/4", form: str = "product", passes: int = 2, u0: float = 0.0,
           psi_fixed: float | None = None, ledger=LEDGER) -> dict:
    """Example 4.1's dynamic net (psi fixed, as the text's "for a fixed psi^ = 1.0") under a reading.

    ``frozen[p]``, ``a-priori[p]``: the page's two MSE readings after pass p (p = 0: untrained), the
    baselines beside them, and the solver's counts.
    """
    psi_fixed = ledger.value("psi_fixed_41") if psi_fixed is None else psi_fixed
    u = I.input_41(reading, form, ledger.value("samples"))
    y = I.record_414(u, gain)
    phi = dynamic_learner(2, ledger.value("nodes_41"), ledger.value("dyn_mu_41"), ledger, u0=u0)
    delays = ledger.value("delays_41")
    model = IdentificationModel(Regressor(tuple(delays["phi"])), Regressor(tuple(delays["psi"])), phi,
                                FixedLearner(psi_fixed))
    frozen, during = [float(identify(model, y, u, passes=0)[0])], []
    for _ in range(passes):
        during.append(float(identify(model, y, u, passes=1, eval_each_pass=False)[1]))
        frozen.append(float(identify(model, y, u, passes=0)[0]))
    return {"gain": gain, "reading": reading, "form": form, "u0": u0, "frozen": frozen,
            "a-priori": [frozen[0]] + during, "baselines": baselines(y, u, 1, psi_fixed=psi_fixed, passes=passes),
            "solver": {"solves": phi.eq.solves, "failures": phi.eq.failures,
                       "relaxations": phi.eq.dynamics_solves}}


def readings_41(readings=tuple(I.R_READINGS), forms=I.INPUT_FORMS_41, gains=None,
                starts=tuple(START_STATES.values()), passes: int = 2, ledger=LEDGER) -> list[dict]:
    """:func:`run_41` for every reading, input form, gain and start state."""
    gains = ledger.value("gains_41") if gains is None else gains
    return [run_41(g, r, f, passes=passes, u0=s, ledger=ledger)
            for r in readings for f in forms for g in gains for s in starts]


def run_44(kind: str = "dynamic", reading: str = "pi k/4", passes: int = max(SETTLE_CAPS), u0: float = 0.0,
           thresholds=SETTLE_THRESHOLDS, caps=SETTLE_CAPS, ledger=LEDGER) -> dict:
    """Example 4.4 (Chen's plant) under a reading: the a-priori MSE per pass, the relative weight change
    per pass, the settled pass per threshold and cap (:func:`settled_table`), baselines, solver counts."""
    if kind not in ("dynamic", "static"):
        raise ValueError(f"kind must be 'dynamic' or 'static', got {kind!r}")
    if passes < max(caps):
        raise ValueError(f"passes ({passes}) must reach the largest cap ({max(caps)})")
    u = I.input_44(reading, ledger.value("samples"))
    y = I.record_chen(u)
    phi, psi = learners_44(kind, ledger, u0=u0)
    _, mse, ch = identify_44(phi, psi, y, u, passes, ledger.value("delays_44"))
    out = {"kind": kind, "reading": reading, "u0": u0, "mse": mse, "changes": ch,
           "settled": settled_table(ch, thresholds, caps), "baselines": baselines(y, u, 2, passes=2)}
    if kind == "dynamic":
        out["solver"] = {name: {"solves": l.eq.solves, "failures": l.eq.failures,
                                "relaxations": l.eq.dynamics_solves, "reasons": dict(l.eq.failure_reasons)}
                         for name, l in (("phi", phi), ("psi", psi))}
    return out


def settled_table(changes: list[float], thresholds=SETTLE_THRESHOLDS, caps=SETTLE_CAPS) -> dict:
    """``{cap: {threshold: settled pass or None}}``: the page's settled pass with the look ended at each cap."""
    out = {}
    for cap in caps:
        if cap > len(changes):
            raise ValueError(f"cap {cap} is beyond the {len(changes)} passes run")
        out[cap] = {t: settled_pass(changes[:cap], t) for t in thresholds}
    return out
