"""The Chapter 4 examples (Sec. 4.3-4.4, Examples 4.1-4.5, Figs. 4.3-4.16) as one command.

::

    python -m arm_studies.chapter4 --out docs/chapter4 --report docs/chapter4_report.md

identifies and controls the single-input plants of Examples 4.1-4.5 with the
dynamical network (:mod:`arm_networks.dynamical`) and the static
MLP of Chapter 3 with back-propagation (:mod:`arm_networks.training`),
both inside the identification model (4.13) and the control law (4.20)
(:mod:`arm_networks.identification`), and writes into ``--out`` the
figures and ``metrics.json`` (every curve, run and probe), and with
``--report`` the page that states, for each claim, whether it reproduces.
Every verdict is computed from the metrics by the ``claim_*`` functions; the
definitions they apply are fixed here, before any number, and printed on the
page. Nothing is tuned to make a claim hold: where the text gives a value it
is used; where it gives none the choice is listed under "Readings" (and in
docs/decisions.md) and kept for every net.

Readings of the scan (the OCR of Sec. 4.3-4.4 is damaged):

* ``r_k = pi k / 4`` ("r_k = 4~ k": a stacked fraction), k = 1 .. 400; the
  Example 4.1 input is
  ``u(k) = 0.1 [sin(0.03 pi r_k) - cos(0.4 r_k) + sin^2(0.5 r_k) - cos^3(0.8 r_k) - cos(1.2 r_k) sin(4.1 r_k)]``
  and Example 4.4's ``0.2 [sin(0.5 r) + cos(2 r) + sin^2(3 r) + cos^3(4 r) + cos(5 r) + sin(20 r)]``.
* (4.14)'s input gain reads 0.5 or 0.8: both are run, every 4.1 / 4.3 claim
  is evaluated on both.
* (4.17) is read as ``y'' = -5 y' - 4 cos(y) + 2 sin(8 y^2) + (1 + |y|) u``
  ("1 + 1y(t)": the bars of ``|y|`` read as 1s), a state-dependent input gain
  of known sign. Its identification input is lost; it is unstable in open loop
  for the offset input it needs (``u ~ 4`` near ``y = 0``), so the data come
  from a PD loop (``u = 25 (r - y) - 10 y'``) around a multi-sine reference.
  ``psi^ = (T^2 / 2) NN_psi``: over one period u acts through ``g T^2 / 2``.
* Example 4.5's frequencies read ``w_1 = pi / 4``, ``w_2 = pi / 2`` ("i7l");
  the second reference input of Example 4.3 is lost:
  ``0.3 sin(0.4 r_k) + 0.2 cos(1.2 r_k)`` (frequencies of the identification input).
* Step sizes the text does not give (Examples 4.2, 4.3, 4.5) are Example
  4.1's; initial weights are Example 4.1's (``W = B = I`` on the first inputs,
  ``c = 0.1``; static: uniform in [0, 1] from seed 0).
* Delays: (4.21)'s convention (``m`` past inputs for ``m_u = m``), which makes
  Example 4.1's NN_phi two-input as its ``B(0) = I`` requires.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from arm_studies.common.figures import save_figure
from arm_studies.common.tables import markdown_table
from arm_studies.common.check import differs, report_check
from arm_studies.jsonable import finite
from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import (DynamicalLearner, FixedLearner, IdentificationModel, Regressor,
                                                    StaticLearner, identify, parameters)
from arm_networks.mlp import Mlp

PROG = "python -m arm_studies.chapter4"
COMMAND = f"{PROG} --out docs/chapter4 --report docs/chapter4_report.md"

CONFIRMED, PARTLY, NOT_CONFIRMED, NOT_EVALUATED = "confirmed", "partly confirmed", "not confirmed", "not evaluated"

K41 = 400                       # samples of the Example 4.1 / 4.4 records
GAINS_41 = (0.5, 0.8)           # the two readings of (4.14)'s input gain
PASSES_41 = {"dynamic": 85, "static": 200}    # Fig. 4.3: 85 cycles; the static net: 200 presentations
DYN_MU_41 = (0.5, 0.5, 0.0)
STATIC_MU_41 = 0.17
MSE_TARGET_41 = 1e-4            # claim (4.1a): below by pass 2
STATIC_MSE_41 = 3e-3            # claim (4.1b): "only reduced to 3e-3" after 200 passes
ABOUT = 3.0                     # "about x": within a factor ABOUT of x
MSE_DEFINITIONS = ("frozen", "a-priori")
STATIC_SEEDS_41 = (1, 2, 3, 4)  # probe: other random initial weights of the static net

PASSES_44 = 200                 # cap of the weight-settling runs
DYN_MU_44 = (0.1, 0.1, 0.0)
STATIC_MU_44 = 0.01
SETTLE_THRESHOLD = 1e-3         # relative weight change per pass, Example 4.4's "stabilized"
SETTLE_PROBES = (1e-2, 1e-4)
CLAIMED_SETTLE = {"dynamic": 14, "static": 55}
SETTLE_FACTOR = 2.0             # "near the claimed count": within this factor

T = 0.01                        # s, sampling period of Examples 4.2 and 4.5 (RK4 at the same step)
K42 = 800                       # 8 s
PASSES_42 = 20
U_LIMIT_45 = 100.0              # actuator limit of the continuous plant in closed loop
OMEGAS_45 = (math.pi / 4, math.pi / 2)
MISMATCH_43 = 0.5               # initial plant output of Example 4.3 (the reference starts at 0)
SETTLE_SKIP = 10                # samples of the 4.3 runs excluded from the "after the transient" RMS

CLAIM_TEXT = {
    "4.1a": "Example 4.1: the dynamic network's MSE is below 1e-4 by the 2nd pass.",
    "4.1b": "Example 4.1: the static MLP (backprop, mu = 0.17) is still at about 3e-3 after 200 passes.",
    "4.1c": "Example 4.1: the dynamic network after 2 passes is better than the static one after 200.",
    "4.2": "Example 4.2: the dynamic identifier (2 + 2 nodes) identifies the continuous plant better than the "
           "static one (4 + 3 nodes).",
    "4.3": "Example 4.3: the dynamic controller tracks the model's trajectories better than the static one.",
    "4.4a": "Example 4.4: the dynamic network's weights settle in fewer passes than the static one's.",
    "4.4b": "Example 4.4: they settle after about 14 (dynamic, mu = 0.1) and 55 (static, mu = 0.01) passes.",
    "4.5": "Example 4.5: the dynamic controller tracks exp(-0.01 t) sin(w t) better than the static one.",
}

DEFINITIONS = [
    "MSE of a pass: the mean over the record of the squared one-step prediction error e(k) = y(k) - y^(k) "
    "(series-parallel: the regressors hold the plant's outputs). Two readings of \"after processing the 400 "
    "data points the MSE was computed\", both evaluated: *frozen*, the MSE of a pass with the weights of the "
    "end of the pass and learning off; *a-priori*, the mean of the squared errors made during the learning "
    "pass. Pass 0 is the untrained net.",
    f"\"About x\": within a factor {ABOUT:g} of x.",
    f"*Settled* (Example 4.4): the first pass p after which the relative change of the weight vector "
    f"(both nets, all weights) per pass, |theta_p - theta_(p-1)| / |theta_(p-1)|, stays below "
    f"{SETTLE_THRESHOLD:g} for every pass up to the cap of {PASSES_44}; never if it is above at the cap "
    f"(fixed before the first Example 4.4 run). "
    f"\"About 14 and 55\": within a factor {SETTLE_FACTOR:g} of each.",
    "Tracking error (Examples 4.3, 4.5): RMS of y_d - y over the whole run (4.3: 400 samples; 4.5: 8 s), "
    "on-line learning on; *better*: a lower RMS. A run whose output is not finite counts as the worst.",
    "Identification (Example 4.2): *better*: a lower frozen MSE after the last pass.",
    "Verdict: *confirmed* if the claim holds in every case (gain readings, MSE readings, references), "
    "*partly confirmed* if in some, *not confirmed* if in none.",
]


# -- the plants and inputs ---------------------------------------------------------------------
def r_k(k):
    return np.pi * np.asarray(k, dtype=float) / 4.0


def input_41(K: int = K41) -> np.ndarray:
    r = r_k(np.arange(1, K + 1))
    return 0.1 * (np.sin(0.03 * np.pi * r) - np.cos(0.4 * r) + np.sin(0.5 * r) ** 2 - np.cos(0.8 * r) ** 3
                  - np.cos(1.2 * r) * np.sin(4.1 * r))


def input_44(K: int = K41) -> np.ndarray:
    r = r_k(np.arange(1, K + 1))
    return 0.2 * (np.sin(0.5 * r) + np.cos(2 * r) + np.sin(3 * r) ** 2 + np.cos(4 * r) ** 3 + np.cos(5 * r)
                  + np.sin(20 * r))


REFERENCE_INPUTS_43 = {
    "u1": ("0.25 sin(0.5 r_k) + 0.3 cos(1.1 r_k)", lambda r: 0.25 * np.sin(0.5 * r) + 0.3 * np.cos(1.1 * r)),
    "u2": ("0.3 sin(0.4 r_k) + 0.2 cos(1.2 r_k) (reading)", lambda r: 0.3 * np.sin(0.4 * r) + 0.2 * np.cos(1.2 * r)),
}


def plant_414(y: float, y1: float, u: float, gain: float) -> float:
    """(4.14): ``y(k+1) = 0.2 [sin y(k) + cos y(k-1) + y(k) y(k-1)] + gain u(k)``."""
    return 0.2 * (math.sin(y) + math.cos(y1) + y * y1) + gain * u


def plant_chen(y: float, u: float) -> float:
    """Example 4.4 (Chen 1990): ``y(k+1) = 0.8 sin(2 y(k)) + 1.2 u(k)``."""
    return 0.8 * math.sin(2.0 * y) + 1.2 * u


def record_414(u: np.ndarray, gain: float, y0: float = 0.0) -> np.ndarray:
    y = np.zeros(len(u))
    y[0] = y0
    prev = y0
    for k in range(len(u) - 1):
        y[k + 1] = plant_414(y[k], prev, u[k], gain)
        prev = y[k]
    return y


def record_chen(u: np.ndarray) -> np.ndarray:
    y = np.zeros(len(u))
    for k in range(len(u) - 1):
        y[k + 1] = plant_chen(y[k], u[k])
    return y


def f_417(x: np.ndarray, u: float) -> np.ndarray:
    """The reading of (4.17): ``y'' = -5 y' - 4 cos y + 2 sin(8 y^2) + (1 + |y|) u``; ``x = (y, y')``."""
    y, v = x
    return np.array([v, -5.0 * v - 4.0 * math.cos(y) + 2.0 * math.sin(8.0 * y * y) + (1.0 + abs(y)) * u])


def rk4_417(x: np.ndarray, u: float, h: float = T) -> np.ndarray:
    """One RK4 step of (4.17) with u held over the step."""
    k1 = f_417(x, u)
    k2 = f_417(x + 0.5 * h * k1, u)
    k3 = f_417(x + 0.5 * h * k2, u)
    k4 = f_417(x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def reference_42(t: np.ndarray) -> np.ndarray:
    """The PD loop's reference for the identification record of Example 4.2 (the scan's input is lost)."""
    return 0.25 * (np.sin(0.5 * t) + np.sin(1.3 * t) + np.sin(3.1 * t) + np.sin(7.3 * t))


def record_417(K: int = K42) -> tuple[np.ndarray, np.ndarray]:
    """(y, y') samples and inputs of the PD loop ``u = 25 (r - y) - 10 y'`` from rest."""
    t = np.arange(K) * T
    r = reference_42(t)
    x = np.zeros(2)
    X, U = np.zeros((K, 2)), np.zeros(K)
    for k in range(K):
        X[k] = x
        U[k] = 25.0 * (r[k] - x[0]) - 10.0 * x[1]
        x = rk4_417(x, U[k])
    return X, U


# -- nets ---------------------------------------------------------------------------------------
def dynamic_learner(n_inputs: int, n_hidden: int, mu, **cfg) -> DynamicalLearner:
    """Example 4.1's start: ``W(0) = B(0) = I``, ``c(0) = 0.1``."""
    lms_kw = {"hidden_error": cfg.pop("hidden_error")} if "hidden_error" in cfg else {}
    net = DynamicalNetwork.identity(DynamicalConfig(n_inputs, n_hidden, **cfg), c=[0.1] * n_hidden)
    return DynamicalLearner(net, LmsConfig(*mu, **lms_kw))


def static_learner(n_inputs: int, n_hidden: int, lr: float, seed: int = 0) -> StaticLearner:
    """Example 4.1's static net: weights and biases uniform in [0, 1] (seed ``seed``)."""
    rng = np.random.default_rng(seed)
    net = Mlp((n_inputs, n_hidden, 1), [rng.uniform(0, 1, (n_hidden, n_inputs)), rng.uniform(0, 1, (1, n_hidden))],
              [rng.uniform(0, 1, n_hidden), rng.uniform(0, 1, 1)])
    return StaticLearner(net, lr)


def _counters(model: IdentificationModel) -> dict:
    out = {}
    for name, l in (("phi", model.phi), ("psi", model.psi)):
        if isinstance(l, DynamicalLearner):
            out[name] = {"solves": l.eq.solves, "failures": l.eq.failures, "max_iterations": l.eq.max_iterations,
                         "mean_iterations": l.eq.total_iterations / max(1, l.eq.solves - l.eq.failures)}
    return out


def _curves(model: IdentificationModel, Y, U, passes: int) -> dict:
    """Both MSE readings of one training: frozen after each pass, and a-priori during it."""
    frozen, during = [], []
    for p in range(passes):
        c = identify(model, Y, U, passes=1, eval_each_pass=False)   # [frozen before the pass, during it]
        frozen.append(float(c[0]))
        during.append(float(c[1]))
    frozen.append(float(identify(model, Y, U, passes=0)[0]))
    return {"frozen": frozen, "a-priori": [frozen[0]] + during}


# -- Example 4.1 --------------------------------------------------------------------------------
def example_41(gain: float, passes: dict, dyn_kw: dict | None = None, psi_fixed: float = 1.0,
               dyn_mu=DYN_MU_41, static: bool = True, static_lr: float = STATIC_MU_41, static_seed: int = 0,
               dynamic: bool = True) -> dict:
    u = input_41()
    y = record_414(u, gain)
    out = {"gain": gain, "psi_fixed": psi_fixed}
    if dynamic:
        dyn = IdentificationModel(Regressor((1,)), Regressor((0,)), dynamic_learner(2, 2, dyn_mu, **(dyn_kw or {})),
                                  FixedLearner(psi_fixed))
        out["dynamic"] = _curves(dyn, y, u, passes["dynamic"])
        out["dynamic_solver"] = _counters(dyn)
        out["_dynamic_model"] = dyn
    if static:
        st = IdentificationModel(Regressor((1,)), Regressor((0,)), static_learner(2, 2, static_lr, seed=static_seed),
                                 FixedLearner(psi_fixed))
        out["static"] = _curves(st, y, u, passes["static"])
        out["_static_model"] = st
    return out


def _v(x) -> float:
    """A metric as a float; None (a non-finite value in metrics.json) is infinite."""
    return math.inf if x is None else float(x)


def _at(curve, p):
    return _v(curve[p]) if p < len(curve) else math.inf


def _min(curve) -> float:
    return min(_v(x) for x in curve)


def claim_41a(runs: list[dict]) -> dict:
    cases = []
    for r in runs:
        for d in MSE_DEFINITIONS:
            v = _at(r["dynamic"][d], 2)
            cases.append({"gain": r["gain"], "definition": d, "mse_pass2": v, "holds": bool(v < MSE_TARGET_41)})
    return _claim("4.1a", cases)


def claim_41b(runs: list[dict]) -> dict:
    cases = []
    for r in runs:
        for d in MSE_DEFINITIONS:
            c = r["static"][d]
            v = _v(c[-1])
            ok = len(c) - 1 >= PASSES_41["static"] and STATIC_MSE_41 / ABOUT <= v <= STATIC_MSE_41 * ABOUT
            cases.append({"gain": r["gain"], "definition": d, "passes": len(c) - 1, "mse_last": v, "holds": bool(ok)})
    return _claim("4.1b", cases)


def claim_41c(runs: list[dict]) -> dict:
    cases = []
    for r in runs:
        for d in MSE_DEFINITIONS:
            a, b = _at(r["dynamic"][d], 2), _v(r["static"][d][-1])
            cases.append({"gain": r["gain"], "definition": d, "dynamic_pass2": a, "static_last": b,
                          "holds": bool(a < b)})
    return _claim("4.1c", cases)


# -- Example 4.4 --------------------------------------------------------------------------------
def relative_changes(thetas: list[np.ndarray]) -> list[float]:
    """``|theta_p - theta_(p-1)| / |theta_(p-1)|`` for p = 1 .. P."""
    out = []
    thetas = [np.asarray(t, dtype=float) for t in thetas]
    for a, b in zip(thetas[:-1], thetas[1:]):
        na = float(np.linalg.norm(a))
        out.append(float(np.linalg.norm(b - a)) / na if na > 0 else math.inf)
    return out


def settled_pass(changes: list[float], threshold: float) -> int | None:
    """First pass p such that changes[q-1] < threshold for every q >= p (None: above at the last pass)."""
    p = None
    for q in range(len(changes), 0, -1):
        if changes[q - 1] < threshold:
            p = q
        else:
            break
    return p


def identify_44(phi, psi, y, u, passes: int):
    """Example 4.4's identification (4.21) pass by pass: the model, the a-priori MSE before the
    first pass and after each one, and the relative weight change of each pass."""
    model = IdentificationModel(Regressor((2,)), Regressor((2,)), phi, psi)
    thetas = [np.concatenate([parameters(phi), parameters(psi)])]
    mse = [float(identify(model, y, u, passes=0)[0])]
    for _ in range(passes):
        mse.append(float(identify(model, y, u, passes=1)[1]))
        thetas.append(np.concatenate([parameters(phi), parameters(psi)]))
    return model, mse, relative_changes(thetas)


def example_44(passes: int, which=("dynamic", "static"), dyn_mu=DYN_MU_44, static_lr=STATIC_MU_44,
               dyn_kw: dict | None = None) -> dict:
    u = input_44()
    y = record_chen(u)
    out = {}
    for kind in which:
        if kind == "dynamic":
            phi = dynamic_learner(3, 2, dyn_mu, **(dyn_kw or {}))
            psi = dynamic_learner(3, 3, dyn_mu, **(dyn_kw or {}))
        else:
            phi, psi = static_learner(3, 3, static_lr, seed=0), static_learner(3, 3, static_lr, seed=1)
        model, mse, ch = identify_44(phi, psi, y, u, passes)
        out[kind] = {"mse": mse, "changes": ch, "passes": passes,
                     "settled": {f"{t:g}": settled_pass(ch, t) for t in (SETTLE_THRESHOLD,) + SETTLE_PROBES},
                     "solver": _counters(model)}
    return out


def claim_44a(r: dict) -> dict:
    key = f"{SETTLE_THRESHOLD:g}"
    d, s = r["dynamic"]["settled"][key], r["static"]["settled"][key]
    big = math.inf
    holds = (d if d is not None else big) < (s if s is not None else big)
    return _claim("4.4a", [{"dynamic": d, "static": s, "holds": bool(holds)}])


def claim_44b(r: dict) -> dict:
    key = f"{SETTLE_THRESHOLD:g}"
    cases = []
    for kind in ("dynamic", "static"):
        p, want = r[kind]["settled"][key], CLAIMED_SETTLE[kind]
        ok = p is not None and want / SETTLE_FACTOR <= p <= want * SETTLE_FACTOR
        cases.append({"net": kind, "settled": p, "claimed": want, "holds": bool(ok)})
    return _claim("4.4b", cases)


# -- Example 4.2 --------------------------------------------------------------------------------
def models_42(dyn_mu=DYN_MU_41) -> dict:
    reg = Regressor((2, 1), 0)          # m_phi0 = 2, m_phi1 = 1, m_uphi = 0 (and the same for psi)
    common = {"psi_scale": T * T / 2, "psi_min": 0.05 * T * T / 2, "u_limit": U_LIMIT_45}
    return {"dynamic": IdentificationModel(reg, reg, dynamic_learner(5, 2, dyn_mu),
                                           dynamic_learner(5, 2, dyn_mu), **common),
            "static": IdentificationModel(reg, reg, static_learner(5, 4, STATIC_MU_41, seed=0),
                                          static_learner(5, 3, STATIC_MU_41, seed=1), **common)}


def example_42(passes: int, dyn_mu=DYN_MU_41, which=("dynamic", "static")) -> dict:
    X, U = record_417()
    out = {"record": {"y_range": [float(X[:, 0].min()), float(X[:, 0].max())],
                      "u_range": [float(U.min()), float(U.max())]}}
    models = {k: v for k, v in models_42(dyn_mu).items() if k in which}
    for kind, model in models.items():
        out[kind] = _curves(model, X, U, passes)
        out[kind]["solver"] = _counters(model)
        out["_" + kind + "_model"] = model
    return out


def claim_42(r: dict) -> dict:
    a, b = _v(r["dynamic"]["frozen"][-1]), _v(r["static"]["frozen"][-1])
    return _claim("4.2", [{"dynamic": a, "static": b, "holds": bool(_lt(a, b))}])


def _lt(a: float, b: float) -> bool:
    """a better (lower) than b; a non-finite value is the worst."""
    a, b = _v(a), _v(b)
    a = a if math.isfinite(a) else math.inf
    b = b if math.isfinite(b) else math.inf
    return a < b


# -- control: Examples 4.3 and 4.5 --------------------------------------------------------------
def _rms(x) -> float:
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        v = float(np.sqrt(np.mean(x * x))) if x.size else math.nan
    return v if math.isfinite(v) else math.inf


def track_414(model: IdentificationModel, gain: float, ref_input, online: bool = True) -> dict:
    """Example 4.3: follow the output of (4.14) driven by ``ref_input`` from a mismatched start."""
    model = copy.deepcopy(model)
    k = np.arange(1, K41 + 1)
    ur = ref_input(r_k(k))
    yr = record_414(ur, gain)
    y, y1 = MISMATCH_43, MISMATCH_43
    model.reset([y], [[y1]])
    ys, us = [y], []
    for i in range(K41 - 1):
        model.evaluate()
        u = model.control(yr[i + 1])
        y, y1 = plant_414(y, y1, u, gain), y
        if not math.isfinite(y):
            break
        model.observe([y], learn=online)
        ys.append(y)
        us.append(u)
    e = yr[:len(ys)] - np.array(ys)
    return {"y_ref": yr.tolist(), "y": ys, "u": us, "rms": _rms(e) if len(ys) == K41 else math.inf,
            "rms_after": _rms(e[SETTLE_SKIP:]) if len(ys) == K41 else math.inf,
            "floor_hits": model.floor_hits, "solver": _counters(model)}


def track_417(model: IdentificationModel, omega: float, online: bool = True) -> dict:
    """Example 4.5: follow ``exp(-0.01 t) sin(w t)`` for 8 s from rest."""
    model = copy.deepcopy(model)
    t = np.arange(K42 + 1) * T
    yd = np.exp(-0.01 * t) * np.sin(omega * t)
    x = np.zeros(2)
    model.reset(list(x))
    ys, us = [0.0], []
    for k in range(K42):
        model.evaluate()
        u = model.control(yd[k + 1])
        x = rk4_417(x, u)
        if not np.all(np.isfinite(x)):
            break
        model.observe(list(x), learn=online)
        ys.append(float(x[0]))
        us.append(u)
    e = yd[:len(ys)] - np.array(ys)
    done = len(ys) == K42 + 1
    return {"t": t.tolist(), "y_d": yd.tolist(), "y": ys, "u": us, "rms": _rms(e) if done else math.inf,
            "max": float(np.max(np.abs(e))) if done else math.inf, "floor_hits": model.floor_hits,
            "u_clips": model.u_clips, "solver": _counters(model)}


def sampling_zero(a: float, h: float) -> float:
    """Zero of the zero-order-hold discretization of ``1 / (s (s + a))`` with period ``h``."""
    e = math.exp(-a * h)
    return -(1.0 - e - a * h * e) / (a * h - 1.0 + e)


def claim_43(runs: list[dict]) -> dict:
    cases = [{"gain": r["gain"], "reference": r["reference"], "dynamic": r["dynamic"]["rms"],
              "static": r["static"]["rms"], "holds": _lt(r["dynamic"]["rms"], r["static"]["rms"])} for r in runs]
    return _claim("4.3", cases)


def claim_45(runs: list[dict]) -> dict:
    cases = [{"omega": r["omega"], "dynamic": r["dynamic"]["rms"], "static": r["static"]["rms"],
              "holds": _lt(r["dynamic"]["rms"], r["static"]["rms"])} for r in runs]
    return _claim("4.5", cases)


# -- verdicts -----------------------------------------------------------------------------------
def verdict(cases: list[dict]) -> str:
    """confirmed if every case holds, partly if some do, not confirmed if none; not evaluated without cases."""
    if not cases:
        return NOT_EVALUATED
    held = sum(bool(c["holds"]) for c in cases)
    return CONFIRMED if held == len(cases) else PARTLY if held else NOT_CONFIRMED


def _claim(key: str, cases: list[dict]) -> dict:
    return {"claim": key, "statement": CLAIM_TEXT[key], "verdict": verdict(cases),
            "holds": sum(bool(c["holds"]) for c in cases), "cases": len(cases), "details": cases}


def evaluate_claims(result: dict) -> list[dict]:
    """Every verdict from the metrics alone (the test recomputes them from metrics.json)."""
    return [claim_41a(result["example_41"]), claim_41b(result["example_41"]), claim_41c(result["example_41"]),
            claim_42(result["example_42"]), claim_43(result["example_43"]), claim_44a(result["example_44"]),
            claim_44b(result["example_44"]), claim_45(result["example_45"])]


# -- computing everything -----------------------------------------------------------------------
def _strip(d):
    """The run dicts without the model objects (keys starting with '_')."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if not k.startswith("_")}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def compute(scale: float = 1.0, probes: bool = True) -> dict:
    """All examples; ``scale`` < 1 shortens every pass count (tests)."""
    def n(p):
        return max(2, int(round(p * scale)))

    passes41 = {k: n(v) for k, v in PASSES_41.items()}
    ex41 = [example_41(g, passes41) for g in GAINS_41]
    ex42 = example_42(n(PASSES_42))
    ex43 = []
    for r in ex41:
        for name, (_, fn) in REFERENCE_INPUTS_43.items():
            ex43.append({"gain": r["gain"], "reference": name,
                         "dynamic": track_414(r["_dynamic_model"], r["gain"], fn),
                         "static": track_414(r["_static_model"], r["gain"], fn)})
    ex44 = example_44(n(PASSES_44))
    ex45 = [{"omega": w, "dynamic": track_417(ex42["_dynamic_model"], w),
             "static": track_417(ex42["_static_model"], w)} for w in OMEGAS_45]
    result = {"example_41": ex41, "example_42": ex42, "example_43": ex43, "example_44": ex44, "example_45": ex45}
    result["probes"] = compute_probes(passes41, ex41, ex42, n(PASSES_44), n(PASSES_42)) if probes else {}
    clean = _strip(result)
    clean["claims"] = evaluate_claims(clean)
    return clean


PROBES_41 = (
    ("psi fixed at the true gain", {"psi_true": True}),
    ("output c^T g(u*) (the (4.6) reading)", {"dyn_kw": {"output": "sigmoid"}}),
    ("saturated hidden error (lambda = c)", {"dyn_kw": {"hidden_error": "saturated"}}),
    ("sigmoid gain 1 (not 20 pi)", {"dyn_kw": {"gain": 1.0}}),
    ("mu_1 = mu_2 = 0.05", {"dyn_mu": (0.05, 0.05, 0.0)}),
    ("psi true, mu_1 = mu_2 = 0.05", {"psi_true": True, "dyn_mu": (0.05, 0.05, 0.0)}),
)


def compute_probes(passes41: dict, ex41, ex42, passes44: int, passes42: int) -> dict:
    """Runs that explain verdicts; they never change one."""
    out = {"example_41": [], "example_41_static": [], "example_42": [], "example_44": {},
           "example_43_offline": [], "example_45_offline": []}
    for label, mu in (("dynamic mu_1 = mu_2 = 0.05", (0.05, 0.05, 0.0)),
                      ("dynamic mu_3 = 0.5 (B learns, y' reaches the nodes)", (0.5, 0.5, 0.5)),
                      ("dynamic mu_1 = mu_2 = mu_3 = 0.05", (0.05, 0.05, 0.05))):
        r = example_42(passes42, dyn_mu=mu, which=("dynamic",))["dynamic"]
        out["example_42"].append({"probe": label, "frozen_last": r["frozen"][-1], "frozen_min": _min(r["frozen"]),
                                  "apriori_last": r["a-priori"][-1], "solver": r["solver"]})
    for label, kw in PROBES_41:
        for g in GAINS_41:
            r = example_41(g, {"dynamic": passes41["dynamic"]}, dyn_kw=kw.get("dyn_kw"),
                           psi_fixed=g if kw.get("psi_true") else 1.0, dyn_mu=kw.get("dyn_mu", DYN_MU_41),
                           static=False)
            out["example_41"].append({"probe": label, "gain": g,
                                      "mse_pass2": {d: _at(r["dynamic"][d], 2) for d in MSE_DEFINITIONS},
                                      "mse_min": {d: _min(r["dynamic"][d]) for d in MSE_DEFINITIONS},
                                      "mse_last": {d: r["dynamic"][d][-1] for d in MSE_DEFINITIONS},
                                      "solver": r["dynamic_solver"]})
    out["example_41_seeds"] = []
    for g in GAINS_41:
        for seed in STATIC_SEEDS_41:
            r = example_41(g, passes41, static_seed=seed, dynamic=False)
            out["example_41_seeds"].append({"gain": g, "seed": seed,
                                            "static_last": {d: _v(r["static"][d][-1]) for d in MSE_DEFINITIONS}})
    out["example_41_psi_true"] = []
    for g in GAINS_41:
        r = example_41(g, passes41, psi_fixed=g)
        out["example_41_psi_true"].append({
            "gain": g, "dynamic_pass2": {d: _at(r["dynamic"][d], 2) for d in MSE_DEFINITIONS},
            "static_last": {d: _v(r["static"][d][-1]) for d in MSE_DEFINITIONS},
            "static_pass2": {d: _at(r["static"][d], 2) for d in MSE_DEFINITIONS}})
    # The best a model of this form can do: least squares of phi on [y(k), y(k-1), 1] (linear + constant).
    for g in GAINS_41:
        u = input_41()
        y = record_414(u, g)
        for psi in (1.0, g):
            A = np.column_stack([y[1:-1], y[:-2], np.ones(len(y) - 2)])
            b = y[2:] - psi * u[1:-1]
            res = b - A @ np.linalg.lstsq(A, b, rcond=None)[0]
            out["example_41_static"].append({"gain": g, "psi": psi, "linear_fit_mse": float(np.mean(res ** 2)),
                                             "target_variance": float(np.var(b))})
    for label, kw in (("dynamic mu = 0.01", {"dyn_mu": (0.01, 0.01, 0.0), "which": ("dynamic",)}),
                      ("static mu = 0.1", {"static_lr": 0.1, "which": ("static",)})):
        r = example_44(passes44, **kw)
        kind = kw["which"][0]
        out["example_44"][label] = {"settled": r[kind]["settled"], "mse_last": r[kind]["mse"][-1]}
    for r in ex41:
        for name, (_, fn) in REFERENCE_INPUTS_43.items():
            out["example_43_offline"].append({
                "gain": r["gain"], "reference": name,
                "dynamic": track_414(r["_dynamic_model"], r["gain"], fn, online=False)["rms"],
                "static": track_414(r["_static_model"], r["gain"], fn, online=False)["rms"]})
    for w in OMEGAS_45:
        out["example_45_offline"].append({
            "omega": w, "dynamic": track_417(ex42["_dynamic_model"], w, online=False)["rms"],
            "static": track_417(ex42["_static_model"], w, online=False)["rms"]})
    return out


# -- figures --------------------------------------------------------------------------------------
def _save(fig, path: Path) -> None:
    save_figure(fig, path, dpi=90)


def _fig(rows=1, cols=1, size=(8, 4.5)):
    from matplotlib.figure import Figure
    fig = Figure(figsize=size)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def write_figures(result: dict, out: Path) -> list[str]:
    names = []
    for r in result["example_41"]:
        fig, ax = _fig(1, 2, (10, 4))
        for j, d in enumerate(MSE_DEFINITIONS):
            a = ax[0][j]
            a.semilogy(r["dynamic"][d], label="dynamic (2 nodes, LMS)", color="tab:blue")
            a.semilogy(r["static"][d], label="static MLP (2 hidden, backprop)", color="tab:red")
            a.axhline(MSE_TARGET_41, color="gray", ls=":", lw=1)
            a.set_xlabel("pass")
            a.set_ylabel(f"MSE ({d})")
            a.grid(True, which="both", alpha=0.3)
        ax[0][0].legend(fontsize=8)
        fig.suptitle(f"Example 4.1, input gain {r['gain']:g}: learning curves (Fig. 4.3 analogue)")
        name = f"ex41_gain{r['gain']:g}.png"
        _save(fig, out / name)
        names.append(name)
    r = result["example_42"]
    fig, ax = _fig(1, 1, (7, 4))
    for kind, color in (("dynamic", "tab:blue"), ("static", "tab:red")):
        ax[0][0].semilogy(np.maximum(r[kind]["frozen"], 1e-300), label=kind, color=color)
    ax[0][0].set_xlabel("pass")
    ax[0][0].set_ylabel("MSE (frozen)")
    ax[0][0].grid(True, which="both", alpha=0.3)
    ax[0][0].legend()
    fig.suptitle("Example 4.2: identification of the (4.17) reading (Figs. 4.4-4.5 analogue)")
    _save(fig, out / "ex42.png")
    names.append("ex42.png")
    for r in result["example_43"]:
        fig, ax = _fig(1, 1, (8, 4))
        a = ax[0][0]
        a.plot(r["dynamic"]["y_ref"], color="black", lw=1.5, label="reference (model output)")
        a.plot(r["dynamic"]["y"], color="tab:blue", lw=1, label="dynamic controller")
        a.plot(r["static"]["y"], color="tab:red", lw=1, ls="--", label="static controller")
        a.set_xlabel("k")
        a.set_ylabel("y")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
        fig.suptitle(f"Example 4.3, gain {r['gain']:g}, reference {r['reference']} (Figs. 4.7-4.10 analogue)")
        name = f"ex43_gain{r['gain']:g}_{r['reference']}.png"
        _save(fig, out / name)
        names.append(name)
    r = result["example_44"]
    fig, ax = _fig(1, 2, (10, 4))
    for kind, color in (("dynamic", "tab:blue"), ("static", "tab:red")):
        ax[0][0].semilogy(np.arange(1, len(r[kind]["changes"]) + 1), np.maximum(r[kind]["changes"], 1e-300),
                          color=color, label=kind)
        ax[0][1].semilogy(np.maximum(r[kind]["mse"], 1e-300), color=color, label=kind)
    ax[0][0].axhline(SETTLE_THRESHOLD, color="gray", ls=":", lw=1)
    ax[0][0].set_ylabel("relative weight change per pass")
    ax[0][1].set_ylabel("MSE (frozen)")
    for a in ax[0]:
        a.set_xlabel("pass")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Example 4.4 (Chen 1990): weight settling and learning curves")
    _save(fig, out / "ex44.png")
    names.append("ex44.png")
    for r in result["example_45"]:
        fig, ax = _fig(1, 1, (8, 4))
        a = ax[0][0]
        d, s = r["dynamic"], r["static"]
        a.plot(d["t"], d["y_d"], color="black", lw=1.5, label="y_d")
        a.plot(d["t"][:len(d["y"])], d["y"], color="tab:blue", lw=1, label="dynamic controller")
        a.plot(s["t"][:len(s["y"])], s["y"], color="tab:red", lw=1, ls="--", label="static controller")
        a.set_xlabel("t (s)")
        a.set_ylabel("y")
        a.set_ylim(-2, 2)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
        fig.suptitle(f"Example 4.5, w = {r['omega'] / math.pi:g} pi (Figs. 4.13-4.16 analogue)")
        name = f"ex45_w{r['omega'] / math.pi:g}pi.png"
        _save(fig, out / name)
        names.append(name)
    return names


# -- report -------------------------------------------------------------------------------------
def _e(x) -> str:
    """A number for the page; None (non-finite in metrics.json) is inf."""
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(x)
    x = _v(x)
    return "inf" if not math.isfinite(x) else f"{x:.2e}"


def _p(x) -> str:
    """A pass number; None: never."""
    return "never" if x is None else str(x)


def _md_table(header: list[str], rows: list[list]) -> str:
    return markdown_table(header, rows) + "\n"


def _evidence(c: dict) -> str:
    k, d = c["claim"], c["details"]
    if k == "4.1a":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {_e(x['mse_pass2'])}" for x in d)
    if k == "4.1b":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {_e(x['mse_last'])} after {x['passes']}" for x in d)
    if k == "4.1c":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {_e(x['dynamic_pass2'])} vs {_e(x['static_last'])}"
                         for x in d)
    if k == "4.2":
        return f"frozen MSE dynamic {_e(d[0]['dynamic'])} vs static {_e(d[0]['static'])}"
    if k == "4.3":
        return "; ".join(f"gain {x['gain']:g} {x['reference']}: RMS {_e(x['dynamic'])} vs {_e(x['static'])}"
                         for x in d)
    if k == "4.4a":
        return f"settled at pass {_p(d[0]['dynamic'])} (dynamic) vs {_p(d[0]['static'])} (static)"
    if k == "4.4b":
        return "; ".join(f"{x['net']}: {_p(x['settled'])} (claimed {x['claimed']})" for x in d)
    if k == "4.5":
        return "; ".join(f"w = {x['omega'] / math.pi:g} pi: RMS {_e(x['dynamic'])} vs {_e(x['static'])}" for x in d)
    return ""


def _failures(solver: dict) -> str:
    parts = [f"{n}: {s['failures']} of {s['solves']} solves failed, iterations mean {s['mean_iterations']:.1f}, "
             f"max {s['max_iterations']}" for n, s in solver.items()]
    return "; ".join(parts) if parts else "-"


def explanations(result: dict) -> dict:
    """The paragraphs under the claims that do not hold; numbers from the probes."""
    claims = {c["claim"]: c for c in result["claims"]}
    pr = result.get("probes") or {}
    out = {}
    if claims["4.1a"]["verdict"] != CONFIRMED and pr.get("example_41"):
        rows = [[p["probe"], f"{p['gain']:g}"] + [_e(p["mse_pass2"][d]) for d in MSE_DEFINITIONS]
                + [_e(p["mse_min"]["frozen"]), _failures(p["solver"])] for p in pr["example_41"]]
        fits = "; ".join(f"gain {f['gain']:g}, psi {f['psi']:g}: {_e(f['linear_fit_mse'])} "
                         f"(variance of the target {_e(f['target_variance'])})" for f in pr["example_41_static"])
        out["4.1a"] = (
            "Probes of the dynamic network (each changes one thing; MSE at pass 2, frozen and a-priori, the lowest "
            "frozen MSE of the run, and the solver's failures):\n\n"
            + _md_table(["probe", "gain", "pass 2 (frozen)", "pass 2 (a-priori)", "lowest (frozen)", "solver"], rows)
            + "\nWith psi fixed at 1 while the plant's gain is 0.5 or 0.8, the target of NN_phi contains "
            "(gain - 1) u(k), which its inputs y(k), y(k-1) do not carry: no NN_phi can reach 1e-4 then. "
            "Least squares of the target on [y(k), y(k-1), 1] (the best linear-plus-constant model, which is "
            "what a saturated dynamic net with the c^T u* output can express): " + fits + ".\n")
    if claims["4.4a"]["verdict"] != CONFIRMED or claims["4.4b"]["verdict"] != CONFIRMED:
        if pr.get("example_44"):
            rows = [[label, _p(v["settled"][f"{SETTLE_THRESHOLD:g}"])]
                    + [_p(v["settled"][f"{t:g}"]) for t in SETTLE_PROBES] + [_e(v["mse_last"])]
                    for label, v in pr["example_44"].items()]
            out["4.4"] = ("Step-size probes (settled pass at the stated threshold and at the probe thresholds):\n\n"
                          + _md_table(["probe", f"{SETTLE_THRESHOLD:g}"] + [f"{t:g}" for t in SETTLE_PROBES]
                                      + ["last MSE"], rows))
    if claims["4.1b"]["verdict"] != CONFIRMED and pr.get("example_41_seeds"):
        rows = [[f"{p['gain']:g}", str(p["seed"])] + [_e(p["static_last"][d]) for d in MSE_DEFINITIONS]
                + ["yes" if STATIC_MSE_41 / ABOUT <= _v(p["static_last"]["frozen"]) <= STATIC_MSE_41 * ABOUT else "no"]
                for p in pr["example_41_seeds"]]
        out["4.1b"] = ("The static net from other random initial weights (uniform in [0, 1]), MSE after the last "
                       "pass:\n\n" + _md_table(["gain", "seed"] + [f"MSE ({d})" for d in MSE_DEFINITIONS]
                                                 + ["about 3e-3 (frozen)"], rows))
    if claims["4.1c"]["verdict"] != CONFIRMED and pr.get("example_41_psi_true"):
        rows = [[f"{p['gain']:g}", d, _e(p["dynamic_pass2"][d]), _e(p["static_pass2"][d]), _e(p["static_last"][d]),
                 "yes" if _lt(p["dynamic_pass2"][d], p["static_last"][d]) else "no"]
                for p in pr["example_41_psi_true"] for d in MSE_DEFINITIONS]
        out["4.1c"] = ("Both nets again with psi fixed at the plant's true gain (the probe that lets NN_phi's target "
                       "be a function of its inputs):\n\n"
                       + _md_table(["gain", "MSE", "dynamic, pass 2", "static, pass 2", "static, last",
                                    "dynamic at 2 below static at the last"], rows))
    if claims["4.2"]["verdict"] != CONFIRMED and pr.get("example_42"):
        r = result["example_42"]
        rows = [[p["probe"], _e(p["frozen_last"]), _e(p["frozen_min"]), _e(p["apriori_last"]), _failures(p["solver"])]
                for p in pr["example_42"]]
        out["4.2"] = (
            f"During a pass the dynamic net predicts well (a-priori MSE {_e(r['dynamic']['a-priori'][-1])} in the "
            f"last pass, against the static net's {_e(r['static']['a-priori'][-1])}), but the weights it ends a "
            f"pass with fit the record badly (frozen {_e(r['dynamic']['frozen'][-1])}): with Example 4.1's step "
            "sizes the LMS rule follows the signal, it does not converge to one model. With mu_3 = 0 the input "
            "weights stay B = I, so only y(k) and y(k-1) reach the two nodes, not y'(k). Probes:\n\n"
            + _md_table(["probe", "frozen, last", "frozen, lowest", "a-priori, last", "solver"], rows))
    if pr.get("example_43_offline") and claims["4.3"]["verdict"] != CONFIRMED:
        rows = [[f"{p['gain']:g}", p["reference"], _e(p["dynamic"]), _e(p["static"])] for p in pr["example_43_offline"]]
        out["4.3"] = ("The same runs without on-line learning (RMS tracking error):\n\n"
                      + _md_table(["gain", "reference", "dynamic", "static"], rows))
    if pr.get("example_45_offline") and claims["4.5"]["verdict"] != CONFIRMED:
        rows = [[f"{p['omega'] / math.pi:g} pi", _e(p["dynamic"]), _e(p["static"])] for p in pr["example_45_offline"]]
        clips = ", ".join(f"{x['dynamic']['u_clips']} / {x['static']['u_clips']}" for x in result["example_45"])
        out["4.5"] = (
            f"(4.20) asks for y(k+1) = y_d(k+1) in one period, but over one period u moves y only by about "
            f"g T^2/2 ({T * T / 2:g} g): any error of a millimetre asks for |u| of tens, and the sampled plant has "
            f"a zero near -1 (the zero-order-hold model of its linearization 1/(s (s + 5)) at y = 0 has its zero at "
            f"{sampling_zero(5.0, T):.4f}), which the one-step inverse cancels, so the command rings. The command sits at the limit |u| = "
            f"{U_LIMIT_45:g} in {clips} of {K42} samples (dynamic / static, per reference). The same runs without "
            "on-line learning (RMS tracking error):\n\n" + _md_table(["w", "dynamic", "static"], rows))
    return out


def report_markdown(result: dict, figures: list[str], out_dir: Path, report_path: Path) -> str:
    fig_dir = Path(os.path.relpath(out_dir.resolve(), report_path.parent.resolve())).as_posix()
    inp = result["inputs"]
    L = ["# Chapter 4: dynamical neural networks for identification and indirect control (Examples 4.1-4.5)", "",
         "Sec. 4.2 - 4.4 and Figs. 4.3 - 4.16 of the dissertation, measured with this implementation "
         "(`arm_networks/dynamical.py`, `identification.py`, `training.py`). Generated, not written: "
         "the verdicts are computed from the measured numbers by `arm_studies/chapter4.py` (`claim_*`); "
         "rerunning the command regenerates this page, the figures and `metrics.json` identically. The "
         "decentralized arm controller of Sec. 4.5 is measured separately.", "",
         "Regenerate (from the repository root; `make chapter4`):", "", "```", COMMAND, "```", ""]
    if inp.get("shortened"):
        L += [f"**This is a shortened configuration** ({inp['shortened']}); the committed page is the full one.", ""]
    L += ["## Readings of the scan", ""]
    L += [f"- {x}" for x in READINGS] + [""]
    L += ["## Definitions", ""] + [f"- {x}" for x in DEFINITIONS] + [""]
    L += ["## Verdicts", "", "| claim | verdict | numbers |", "|---|---|---|"]
    for c in result["claims"]:
        L.append(f"| ({c['claim']}) {c['statement']} | **{c['verdict']}** | {_evidence(c)} |")
    L.append("")
    ex = explanations(result)
    # 4.1
    L += ["## Example 4.1: identification of (4.14)", "",
          f"Dynamic net: 2 nodes, W(0) = B(0) = I, c(0) = [0.1, 0.1], mu = {DYN_MU_41}, sigmoid "
          f"(2/pi) atan(20 pi u), {inp['passes']['example_41']['dynamic']} passes; static MLP 2-2-1, weights in "
          f"[0, 1], backprop mu = {STATIC_MU_41}, {inp['passes']['example_41']['static']} passes; NN_psi fixed at 1; "
          "inputs y(k), y(k-1).", ""]
    rows = []
    for r in result["example_41"]:
        for d in MSE_DEFINITIONS:
            dc, sc = r["dynamic"][d], r["static"][d]
            rows.append([f"{r['gain']:g}", d, _e(dc[0]), _e(_at(dc, 1)), _e(_at(dc, 2)), _e(dc[-1]), _e(_min(dc)),
                         _e(_at(sc, 2)), _e(sc[-1]), _e(_min(sc))])
    L += [_md_table(["gain", "MSE", "dyn pass 0", "dyn 1", "dyn 2", "dyn last", "dyn lowest", "static 2",
                     "static last", "static lowest"], rows)]
    L += ["Solver: " + "; ".join(f"gain {r['gain']:g}: {_failures(r['dynamic_solver'])}"
                                 for r in result["example_41"]) + ".", ""]
    L += [f"![Example 4.1, gain {r['gain']:g}]({fig_dir}/ex41_gain{r['gain']:g}.png)" for r in result["example_41"]]
    L.append("")
    if "4.1a" in ex:
        L += ["**Why it differs** (interpretation; the numbers are measured):", "", ex["4.1a"], ""]
    for key in ("4.1b", "4.1c"):
        if key in ex:
            L += [ex[key], ""]
    # 4.2
    r = result["example_42"]
    L += ["## Example 4.2: identification of the continuous plant (4.17)", "",
          f"Record: {K42} samples (8 s, T = {T:g} s, RK4) of the PD loop around the multi-sine reference, y in "
          f"[{r['record']['y_range'][0]:.3f}, {r['record']['y_range'][1]:.3f}], u in "
          f"[{r['record']['u_range'][0]:.2f}, {r['record']['u_range'][1]:.2f}]. Inputs of both nets: y(k), y(k-1), "
          f"y(k-2), y'(k), y'(k-1); psi^ = (T^2/2) NN_psi; {inp['passes']['example_42']} passes.", ""]
    L += [_md_table(["net", "pass 0", "pass 1", "last (frozen)", "last (a-priori)", "solver"],
                    [[k, _e(r[k]["frozen"][0]), _e(_at(r[k]["frozen"], 1)), _e(r[k]["frozen"][-1]),
                      _e(r[k]["a-priori"][-1]), _failures(r[k].get("solver", {}))] for k in ("dynamic", "static")])]
    L += [f"![Example 4.2]({fig_dir}/ex42.png)", ""]
    if "4.2" in ex:
        L += ["**Why it differs** (interpretation; the numbers are measured):", "", ex["4.2"], ""]
    # 4.3
    L += ["## Example 4.3: tracking the model's trajectories", "",
          f"The nets identified in Example 4.1 control (4.14) with (4.20) and on-line learning; the plant starts at "
          f"y = {MISMATCH_43:g}, the reference (the plant model driven by the input below) at 0; {K41} samples; "
          f"psi floor {1e-3:g}.", ""]
    L += [_md_table(["gain", "reference input", "dynamic RMS", f"dynamic RMS after {SETTLE_SKIP}", "static RMS",
                     f"static RMS after {SETTLE_SKIP}", "floor hits (dyn / static)"],
                    [[f"{x['gain']:g}", REFERENCE_INPUTS_43[x["reference"]][0], _e(x["dynamic"]["rms"]),
                      _e(x["dynamic"]["rms_after"]), _e(x["static"]["rms"]), _e(x["static"]["rms_after"]),
                      f"{x['dynamic']['floor_hits']} / {x['static']['floor_hits']}"] for x in result["example_43"]])]
    L += [f"![Example 4.3]({fig_dir}/ex43_gain{x['gain']:g}_{x['reference']}.png)" for x in result["example_43"]]
    L.append("")
    if "4.3" in ex:
        L += [ex["4.3"], ""]
    # 4.4
    r = result["example_44"]
    key = f"{SETTLE_THRESHOLD:g}"
    L += ["## Example 4.4: Chen's plant, weight settling", "",
          f"Dynamic: NN_phi 2 nodes, NN_psi 3 nodes, mu = {DYN_MU_44}; static: 3 and 3 hidden, backprop mu = "
          f"{STATIC_MU_44}; inputs y(k), y(k-1), y(k-2) (m1 = m2 = 2); cap {r['dynamic']['passes']} passes.", ""]
    L += [_md_table(["net", f"settled ({key})"] + [f"settled ({t:g}, probe)" for t in SETTLE_PROBES]
                    + ["MSE pass 0", "MSE last", "solver"],
                    [[k, _p(r[k]["settled"][key])] + [_p(r[k]["settled"][f"{t:g}"]) for t in SETTLE_PROBES]
                     + [_e(r[k]["mse"][0]), _e(r[k]["mse"][-1]), _failures(r[k]["solver"])]
                     for k in ("dynamic", "static")])]
    L += [f"![Example 4.4]({fig_dir}/ex44.png)", ""]
    if "4.4" in ex:
        L += ["**Why it differs**:", "", ex["4.4"], ""]
    # 4.5
    L += ["## Example 4.5: tracking with the continuous plant", "",
          f"The nets identified in Example 4.2 control the (4.17) reading with (4.20) and on-line learning, from "
          f"rest, 8 s; |u| <= {U_LIMIT_45:g}; psi floor 0.05 T^2/2.", ""]
    L += [_md_table(["w", "dynamic RMS", "dynamic max", "static RMS", "static max", "u clips (dyn / static)",
                     "floor hits (dyn / static)"],
                    [[f"{x['omega'] / math.pi:g} pi", _e(x["dynamic"]["rms"]), _e(x["dynamic"]["max"]),
                      _e(x["static"]["rms"]), _e(x["static"]["max"]),
                      f"{x['dynamic']['u_clips']} / {x['static']['u_clips']}",
                      f"{x['dynamic']['floor_hits']} / {x['static']['floor_hits']}"] for x in result["example_45"]])]
    L += [f"![Example 4.5, w = {x['omega'] / math.pi:g} pi]({fig_dir}/ex45_w{x['omega'] / math.pi:g}pi.png)"
          for x in result["example_45"]]
    L.append("")
    if "4.5" in ex:
        L += ["**Why it differs** (interpretation; the numbers are measured):", "", ex["4.5"], ""]
    return "\n".join(L).rstrip() + "\n"


READINGS = [
    "r_k = pi k / 4 (\"r_k = 4~ k\"), k = 1 .. 400. Example 4.1's input u(k) = 0.1 [sin(0.03 pi r_k) - "
    "cos(0.4 r_k) + sin^2(0.5 r_k) - cos^3(0.8 r_k) - cos(1.2 r_k) sin(4.1 r_k)]; Example 4.4's u(k) = "
    "0.2 [sin(0.5 r_k) + cos(2 r_k) + sin^2(3 r_k) + cos^3(4 r_k) + cos(5 r_k) + sin(20 r_k)].",
    "(4.14)'s input gain reads 0.5 or 0.8: both are run; the Example 4.1 and 4.3 claims are evaluated on both.",
    "(4.17) is read as y'' = -5 y' - 4 cos(y) + 2 sin(8 y^2) + (1 + |y|) u (\"1 + 1y(t)\": the bars of |y| read as "
    "1s): a state-dependent input gain of known sign. Its identification input is lost, and the plant needs "
    "u ~ 4 to stay near y = 0 and runs away under that offset in open loop, so the record comes from a PD loop "
    "u = 25 (r - y) - 10 y' around r = 0.25 [sin(0.5 t) + sin(1.3 t) + sin(3.1 t) + sin(7.3 t)]. Over one period u "
    "acts through about g T^2/2, so psi^ = (T^2/2) NN_psi.",
    "Example 4.5's frequencies read w_1 = pi/4 and w_2 = pi/2 (\"i7l\"). Example 4.3's second reference input is "
    "lost: 0.3 sin(0.4 r_k) + 0.2 cos(1.2 r_k) is used (frequencies of the identification input).",
    "Step sizes the text does not give (Examples 4.2, 4.3, 4.5) are Example 4.1's; initial weights everywhere are "
    "Example 4.1's: W = I, B = I on the first inputs, c = 0.1; static nets uniform in [0, 1] (seed 0, and seed 1 "
    "for the second net). Example 4.4's static initial weights are not given either: the same rule.",
    "Delays follow (4.21): m past inputs for m_u = m, m + 1 output samples for m_i = m; Example 4.1's NN_phi then "
    "has the two inputs its B(0) = I (2 x 2) needs. Example 4.3 starts the plant at y = 0.5 (the text gives no "
    "value for the mismatch).",
]


# -- command ------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The Chapter 4 examples (4.1-4.5): curves, runs, figures, "
                                "metrics and the report page with computed verdicts.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the figures and metrics.json")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--scale", type=float, default=1.0, metavar="X",
                   help="multiply every pass count by X (0 < X <= 1; tests)")
    p.add_argument("--no-probes", action="store_true", help="skip the probe runs")
    p.add_argument("--check", action="store_true",
                   help="write nothing: regenerate and compare with the files in --out and --report "
                        "(exit 1 if any differs)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


TRACES = ("t", "y_d", "y_ref", "y", "u")   # per-sample signals of the tracking runs: in the figures only


def without_traces(obj):
    """``obj`` without the per-sample signals of the tracking runs (metrics.json keeps the numbers)."""
    if isinstance(obj, dict):
        is_run = "rms" in obj
        return {k: without_traces(v) for k, v in obj.items() if not (is_run and k in TRACES)}
    if isinstance(obj, list):
        return [without_traces(v) for v in obj]
    return obj


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if not (math.isfinite(args.scale) and 0 < args.scale <= 1):
        print(f"{PROG}: error: --scale must be in (0, 1], got {args.scale!r}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    if not args.check:
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2
    result = compute(args.scale, probes=not args.no_probes)
    shortened = []
    if args.scale != 1.0:
        shortened.append(f"pass counts x {args.scale:g}")
    if args.no_probes:
        shortened.append("no probes")

    def n(p):
        return max(2, int(round(p * args.scale)))

    result["inputs"] = {"command": COMMAND, "shortened": "; ".join(shortened),
                        "passes": {"example_41": {k: n(v) for k, v in PASSES_41.items()},
                                   "example_42": n(PASSES_42), "example_44": n(PASSES_44)},
                        "readings": READINGS, "definitions": DEFINITIONS}
    result = {k: result[k] for k in ("inputs", "claims", "example_41", "example_42", "example_43", "example_44",
                                     "example_45", "probes")}
    metrics = json.dumps(finite(without_traces(result)), indent=1, allow_nan=False) + "\n"
    if args.check:
        return _check(result, metrics, args)
    figures = write_figures(result, args.out)
    (args.out / "metrics.json").write_text(metrics)
    if args.report is not None:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(report_markdown(result, figures, args.out, args.report))
    if not args.quiet:
        for c in result["claims"]:
            print(f"({c['claim']}) {c['verdict']}: {_evidence(c)}")
        print(f"{PROG}: done in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def _check(result: dict, metrics: str, args) -> int:
    """Regenerate into a temporary folder and compare byte for byte with the committed files."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        figures = write_figures(result, tmp)
        differ = [str(args.out / name) for name in figures if differs(args.out / name, (tmp / name).read_bytes())]
    if differs(args.out / "metrics.json", metrics):
        differ.append(str(args.out / "metrics.json"))
    if args.report is not None and differs(args.report, report_markdown(result, figures, args.out, args.report)):
        differ.append(str(args.report))
    return report_check(PROG, differ, len(figures) + 1 + (args.report is not None), args.quiet)


if __name__ == "__main__":
    raise SystemExit(main())
