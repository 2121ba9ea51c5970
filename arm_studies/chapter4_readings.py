"""Chapter 4 readings, baselines and sensitivities as data a study can run (issue 23); not on the page yet.

Three things the Chapter 4 page (:mod:`arm_studies.chapter4`, which reads
``r_k = pi k / 4`` and Example 4.1's last term as one product) does not do:

1. **Readings of the inputs** (:data:`R_READINGS`, :data:`INPUT_FORMS_41`).
   The OCR prints ``r_k = 4~ k`` for Examples 4.1 and 4.4. Three readings:
   ``pi k / 4``, ``pi k / 100`` and ``k / 100``. Example 4.1's input ends
   ``- cos(1.2 r_k)`` / ``sine 4.1 r_k)]`` across a line break, the operator
   lost: one product ``- cos(1.2 r_k) sin(4.1 r_k)`` (five terms) or six
   additive terms ``- cos(1.2 r_k) - sin(4.1 r_k)`` (Example 4.4's input has
   six additive terms). :func:`input_evidence` measures, per reading, what
   the OCR-based arguments rest on: the components above the Nyquist
   frequency (``omega dr > pi``, ``dr`` the step of ``r_k``), the components
   that vanish identically at the samples, the number of distinct input
   values and the period of the sampled input. Which reading is the text's
   is for the readings ledger to declare, from this evidence, not from the
   verdicts.
2. **Baselines for every MSE threshold** (:func:`baselines`): the trivial
   predictor ``y^(k+1) = y(k)`` and the least-squares linear model of the same
   structure as the net model (4.13), ``y^(k+1) = phi^ + psi^ u(k)`` with
   ``phi^`` and ``psi^`` affine in the nets' regressors (``psi^`` fixed where
   the nets' is, Example 4.1's ``psi = 1.0``), under both MSE readings of the
   page: *frozen* (the model at the end of the pass, learning off: the batch
   least-squares fit) and *a-priori* (the errors made while learning during
   the pass: recursive least squares, from zero, over the passes). The
   trivial predictor learns nothing: both readings are one number.
3. **Sensitivities that decide verdicts**: Example 4.4's settled pass over
   thresholds and caps (:func:`settled_table`, from one run to the largest
   cap: the cap only ends the look), and the start state of the dynamical
   nets, ``u(0) = 0`` against ``1e-6`` (:data:`START_STATES`).

:func:`run_41` and :func:`run_44` run the examples under a reading;
:func:`readings_41` gives Example 4.1's dynamic net at pass 2 with its
baselines for every reading, form, gain and start state. The plants, the
nets' initial weights and step sizes are the page's (imported from
:mod:`arm_studies.chapter4`).
"""
from __future__ import annotations

import math

import numpy as np

from arm_studies.chapter4 import (DYN_MU_41, DYN_MU_44, GAINS_41, K41, STATIC_MU_44, identify_44, record_414,
                                  record_chen, settled_pass, static_learner)
from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import (DynamicalLearner, FixedLearner, IdentificationModel, Regressor,
                                                    identify)

R_READINGS = {
    "pi k/4": math.pi / 4.0,      # the page's reading: "4~" as pi/4
    "pi k/100": math.pi / 100.0,
    "k/100": 1.0 / 100.0,
}
INPUT_FORMS_41 = ("product", "six terms")
START_STATES = {"u(0) = 0": 0.0, "u(0) = 1e-6": 1e-6}
SETTLE_THRESHOLDS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)
SETTLE_CAPS = (50, 100, 200)
TOL = 1e-12                       # two sampled input values closer than this are the same value

# Components (name, amplitude sign, function of omega r, omega) of the inputs, so that evidence can be per term.
_TERMS_41 = [("sin(0.03 pi r)", 1.0, np.sin, 0.03 * math.pi), ("cos(0.4 r)", -1.0, np.cos, 0.4),
             ("sin^2(0.5 r)", 1.0, lambda x: np.sin(x) ** 2, 0.5), ("cos^3(0.8 r)", -1.0, lambda x: np.cos(x) ** 3, 0.8)]
_TERMS_44 = [("sin(0.5 r)", 1.0, np.sin, 0.5), ("cos(2 r)", 1.0, np.cos, 2.0),
             ("sin^2(3 r)", 1.0, lambda x: np.sin(x) ** 2, 3.0), ("cos^3(4 r)", 1.0, lambda x: np.cos(x) ** 3, 4.0),
             ("cos(5 r)", 1.0, np.cos, 5.0), ("sin(20 r)", 1.0, np.sin, 20.0)]


def _check(reading: str, form: str | None = None) -> None:
    if reading not in R_READINGS:
        raise ValueError(f"reading must be one of {tuple(R_READINGS)}, got {reading!r}")
    if form is not None and form not in INPUT_FORMS_41:
        raise ValueError(f"form must be one of {INPUT_FORMS_41}, got {form!r}")


def r_k(k, reading: str = "pi k/4") -> np.ndarray:
    """``r_k`` under a reading of the OCR's ``r_k = 4~ k``."""
    _check(reading)
    return R_READINGS[reading] * np.asarray(k, dtype=float)


def _terms_41(form: str):
    if form == "product":
        return _TERMS_41 + [("cos(1.2 r) sin(4.1 r)", -1.0, None, (1.2, 4.1))]
    return _TERMS_41 + [("cos(1.2 r)", -1.0, np.cos, 1.2), ("sin(4.1 r)", -1.0, np.sin, 4.1)]


def _term_values(term, r: np.ndarray) -> np.ndarray:
    _, sign, f, w = term
    if f is None:     # the product reading's last term
        return sign * np.cos(w[0] * r) * np.sin(w[1] * r)
    return sign * f(w * r)


def input_41(reading: str = "pi k/4", form: str = "product", K: int = K41) -> np.ndarray:
    """Example 4.1's u(k), k = 1 .. K: ``0.1 [sin(0.03 pi r) - cos(0.4 r) + sin^2(0.5 r) - cos^3(0.8 r) - ...]``.

    ``form="product"``: the last term ``- cos(1.2 r) sin(4.1 r)`` (the page's);
    ``"six terms"``: ``- cos(1.2 r) - sin(4.1 r)``.
    """
    _check(reading, form)
    r = r_k(np.arange(1, K + 1), reading)
    return 0.1 * sum(_term_values(t, r) for t in _terms_41(form))


def input_44(reading: str = "pi k/4", K: int = K41) -> np.ndarray:
    """Example 4.4's u(k) = 0.2 [sin(0.5 r) + cos(2 r) + sin^2(3 r) + cos^3(4 r) + cos(5 r) + sin(20 r)]."""
    _check(reading)
    r = r_k(np.arange(1, K + 1), reading)
    return 0.2 * sum(_term_values(t, r) for t in _TERMS_44)


def _period(u: np.ndarray) -> int | None:
    """Smallest P <= len(u) / 2 with u(k + P) = u(k) for all k (within TOL); None: no repetition."""
    for p in range(1, len(u) // 2 + 1):
        if np.max(np.abs(u[p:] - u[:-p])) < TOL:
            return p
    return None


def input_evidence(example: str, reading: str, form: str = "product", K: int = K41) -> dict:
    """What the sampled input is under a reading: aliased and vanishing terms, distinct values, period.

    ``example``: ``"4.1"`` or ``"4.4"``. A term is *above Nyquist* if one of its
    frequencies ``omega`` (the harmonics of ``sin^2`` and ``cos^3`` included:
    ``2 omega``, ``3 omega``) has ``omega dr > pi``; it *vanishes* if its sampled
    values are all below ``TOL``. ``span`` is the range of ``r_k``.
    """
    _check(reading, form if example == "4.1" else None)
    if example not in ("4.1", "4.4"):
        raise ValueError(f"example must be '4.1' or '4.4', got {example!r}")
    terms = _terms_41(form) if example == "4.1" else _TERMS_44
    dr = R_READINGS[reading]
    r = r_k(np.arange(1, K + 1), reading)
    above, vanishing = [], []
    for t in terms:
        name, _, f, w = t
        harmonic = 2 if name.startswith("sin^2") else 3 if name.startswith("cos^3") else 1
        omegas = (w[0] + w[1],) if f is None else (harmonic * w,)
        if any(o * dr > math.pi for o in omegas):
            above.append(name)
        if np.max(np.abs(_term_values(t, r))) < TOL:
            vanishing.append(name)
    u = input_41(reading, form, K) if example == "4.1" else input_44(reading, K)
    distinct = len(np.unique(np.round(u / TOL) * TOL))
    return {"example": example, "reading": reading, "form": form if example == "4.1" else None,
            "dr": dr, "span": [float(r[0]), float(r[-1])], "above_nyquist": above, "vanishing": vanishing,
            "distinct_values": int(distinct), "period": _period(u)}


# -- baselines ------------------------------------------------------------------------------------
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

    ``delay``: the nets' regressor ``y(k) .. y(k - delay)``. Linear model:
    ``phi^ = a^T [1, z]``, ``psi^ = psi_fixed`` or ``b^T [1, z]``. ``frozen``:
    the batch least-squares fit evaluated on the record (the best such model
    at the end of any pass); ``a-priori``: per pass, the mean squared a-priori
    error of recursive least squares (``theta(0) = 0``, ``P(0) = p0 I``, no
    forgetting) continued over ``passes`` passes of the record.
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


# -- runs -----------------------------------------------------------------------------------------
def _dynamic(n_inputs: int, n_hidden: int, mu, u0: float) -> DynamicalLearner:
    """The page's dynamical net (W = B = I, c = 0.1) started at u(0) = u0 on every hidden node."""
    net = DynamicalNetwork.identity(DynamicalConfig(n_inputs, n_hidden), c=[0.1] * n_hidden)
    return DynamicalLearner(net, LmsConfig(*mu), u0=[u0] * n_hidden)


def run_41(gain: float, reading: str = "pi k/4", form: str = "product", passes: int = 2, u0: float = 0.0,
           psi_fixed: float = 1.0, mu=DYN_MU_41) -> dict:
    """Example 4.1's dynamic net (psi fixed, as the text's "for a fixed psi^ = 1.0") under a reading.

    ``frozen[p]``, ``a-priori[p]``: the page's two MSE readings after pass p
    (p = 0: untrained), the baselines beside them, and the solver's counts.
    """
    u = input_41(reading, form)
    y = record_414(u, gain)
    phi = _dynamic(2, 2, mu, u0)
    model = IdentificationModel(Regressor((1,)), Regressor((0,)), phi, FixedLearner(psi_fixed))
    frozen, during = [float(identify(model, y, u, passes=0)[0])], []
    for _ in range(passes):
        during.append(float(identify(model, y, u, passes=1, eval_each_pass=False)[1]))
        frozen.append(float(identify(model, y, u, passes=0)[0]))
    return {"gain": gain, "reading": reading, "form": form, "u0": u0, "frozen": frozen,
            "a-priori": [frozen[0]] + during, "baselines": baselines(y, u, 1, psi_fixed=psi_fixed, passes=passes),
            "solver": {"solves": phi.eq.solves, "failures": phi.eq.failures,
                       "relaxations": phi.eq.dynamics_solves}}


def readings_41(readings=tuple(R_READINGS), forms=INPUT_FORMS_41, gains=GAINS_41,
                starts=tuple(START_STATES.values()), passes: int = 2) -> list[dict]:
    """:func:`run_41` for every reading, input form, gain and start state."""
    return [run_41(g, r, f, passes=passes, u0=s) for r in readings for f in forms for g in gains for s in starts]


def run_44(kind: str = "dynamic", reading: str = "pi k/4", passes: int = max(SETTLE_CAPS), u0: float = 0.0,
           thresholds=SETTLE_THRESHOLDS, caps=SETTLE_CAPS) -> dict:
    """Example 4.4 (Chen's plant) under a reading: the a-priori MSE per pass, the relative weight change
    per pass, the settled pass per threshold and cap (:func:`settled_table`), baselines, solver counts."""
    if kind not in ("dynamic", "static"):
        raise ValueError(f"kind must be 'dynamic' or 'static', got {kind!r}")
    if passes < max(caps):
        raise ValueError(f"passes ({passes}) must reach the largest cap ({max(caps)})")
    u = input_44(reading)
    y = record_chen(u)
    if kind == "dynamic":
        phi, psi = _dynamic(3, 2, DYN_MU_44, u0), _dynamic(3, 3, DYN_MU_44, u0)
    else:
        phi, psi = static_learner(3, 3, STATIC_MU_44, seed=0), static_learner(3, 3, STATIC_MU_44, seed=1)
    _, mse, ch = identify_44(phi, psi, y, u, passes)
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
