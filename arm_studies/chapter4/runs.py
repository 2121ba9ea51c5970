"""The runs of the Chapter 4 study, as data: one :class:`~arm_graph.sweep_study.StudyRun` per example
(and per gain of (4.14)), each a function of a JSON configuration, so that the sweep runner caches them,
runs them serially or on ``--workers N`` with the same numbers. Every setting comes from the ledger."""
from __future__ import annotations

import copy
import math

import numpy as np

from arm_graph.sweep_study import StudyRun
from arm_networks.identification import FixedLearner, IdentificationModel, Regressor, identify, parameters

from . import inputs as I
from .nets import counters, curves, dynamic_learner, static_learner
from .readings import LEDGER

HERE = "arm_studies.chapter4.runs"


def ledger_of(config: dict):
    """The ledger of a run: the study's, with the run's ``readings`` replacing values (an alternative)."""
    return LEDGER.replaced(**config.get("readings", {})) if config.get("readings") else LEDGER


def passes(scale: float, ledger=LEDGER) -> dict:
    """The pass counts, each times ``scale`` (at least 2: tests shorten the study)."""
    def n(p):
        return max(2, int(round(p * scale)))

    return {"example_41": {k: n(v) for k, v in ledger.value("passes_41").items()},
            "example_42": n(ledger.value("passes_42")), "example_44": n(ledger.value("passes_44"))}


def record_41(gain: float, ledger=LEDGER):
    u = I.input_41(ledger.value("r_k"), ledger.value("input_form_41"), ledger.value("samples"))
    return u, I.record_414(u, gain)


# -- Example 4.1 -----------------------------------------------------------------------------
def example_41(gain: float, npasses: dict, ledger=LEDGER, dyn_kw: dict | None = None, psi_fixed: float | None = None,
               dyn_mu=None, static: bool = True, static_seed: int | None = None, dynamic: bool = True) -> dict:
    u, y = record_41(gain, ledger)
    psi_fixed = ledger.value("psi_fixed_41") if psi_fixed is None else psi_fixed
    dyn_mu = ledger.value("dyn_mu_41") if dyn_mu is None else dyn_mu
    delays, n = ledger.value("delays_41"), ledger.value("nodes_41")
    out = {"gain": gain, "psi_fixed": psi_fixed}
    if dynamic:
        dyn = IdentificationModel(Regressor(tuple(delays["phi"])), Regressor(tuple(delays["psi"])),
                                  dynamic_learner(2, n, dyn_mu, ledger, **(dyn_kw or {})), FixedLearner(psi_fixed))
        out["dynamic"] = curves(dyn, y, u, npasses["dynamic"])
        out["dynamic_solver"] = counters(dyn)
        out["_dynamic_model"] = dyn
    if static:
        seed = ledger.value("static_seeds")[0] if static_seed is None else static_seed
        st = IdentificationModel(Regressor(tuple(delays["phi"])), Regressor(tuple(delays["psi"])),
                                 static_learner(2, n, ledger.value("static_mu_41"), seed, ledger),
                                 FixedLearner(psi_fixed))
        out["static"] = curves(st, y, u, npasses["static"])
        out["_static_model"] = st
    return out


# -- Example 4.3 -----------------------------------------------------------------------------
def _rms(x) -> float:
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        v = float(np.sqrt(np.mean(x * x))) if x.size else math.nan
    return v if math.isfinite(v) else math.inf


def track_414(model: IdentificationModel, gain: float, reference: str, online: bool = True, ledger=LEDGER) -> dict:
    """Example 4.3: follow the output of (4.14) driven by the reference input from a mismatched start."""
    K, y0, skip = ledger.values("samples", "mismatch_43", "settle_skip")
    ledger.value("reference_43")
    model = copy.deepcopy(model)
    yr = I.record_414(I.REFERENCES_43[reference](I.r_k(np.arange(1, K + 1), ledger.value("r_k"))), gain)
    y, y1 = y0, y0
    model.reset([y], [[y1]])
    ys, us = [y], []
    for i in range(K - 1):
        model.evaluate()
        u = model.control(yr[i + 1])
        y, y1 = I.plant_414(y, y1, u, gain), y
        if not math.isfinite(y):
            break
        model.observe([y], learn=online)
        ys.append(y)
        us.append(u)
    e = yr[:len(ys)] - np.array(ys)
    return {"y_ref": yr.tolist(), "y": ys, "u": us, "rms": _rms(e) if len(ys) == K else math.inf,
            "rms_after": _rms(e[skip:]) if len(ys) == K else math.inf,
            "floor_hits": model.floor_hits, "solver": counters(model)}


def examples_41_43(config: dict) -> dict:
    """Study run: Example 4.1 at one gain, then Example 4.3 with its nets (and, with ``probes``, without
    on-line learning)."""
    ledger = ledger_of(config)
    gain = config["gain"]
    r = example_41(gain, config["passes"], ledger)
    ex43, offline = [], []
    for name in ledger.value("reference_43"):
        ex43.append({"gain": gain, "reference": name,
                     "dynamic": track_414(r["_dynamic_model"], gain, name, ledger=ledger),
                     "static": track_414(r["_static_model"], gain, name, ledger=ledger)})
        if config.get("probes"):
            offline.append({"gain": gain, "reference": name,
                            "dynamic": track_414(r["_dynamic_model"], gain, name, False, ledger)["rms"],
                            "static": track_414(r["_static_model"], gain, name, False, ledger)["rms"]})
    return {"example_41": _strip(r), "example_43": ex43, "offline_43": offline}


# -- Example 4.4 -----------------------------------------------------------------------------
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


def identify_44(phi, psi, y, u, npasses: int, delays: int):
    """Example 4.4's identification (4.21) pass by pass: the model, the a-priori MSE before the
    first pass and after each one, and the relative weight change of each pass."""
    model = IdentificationModel(Regressor((delays,)), Regressor((delays,)), phi, psi)
    thetas = [np.concatenate([parameters(phi), parameters(psi)])]
    mse = [float(identify(model, y, u, passes=0)[0])]
    for _ in range(npasses):
        mse.append(float(identify(model, y, u, passes=1)[1]))
        thetas.append(np.concatenate([parameters(phi), parameters(psi)]))
    return model, mse, relative_changes(thetas)


def learners_44(kind: str, ledger=LEDGER, dyn_mu=None, static_lr=None, u0=None):
    """NN_phi and NN_psi of Example 4.4 (``kind``: dynamic or static)."""
    m = ledger.value("delays_44") + 1
    n_phi, n_psi = ledger.value("nodes_44")[kind]
    if kind == "dynamic":
        mu = ledger.value("dyn_mu_44") if dyn_mu is None else dyn_mu
        return dynamic_learner(m, n_phi, mu, ledger, u0), dynamic_learner(m, n_psi, mu, ledger, u0)
    lr = ledger.value("static_mu_44") if static_lr is None else static_lr
    s_phi, s_psi = ledger.value("static_seeds")
    return static_learner(m, n_phi, lr, s_phi, ledger), static_learner(m, n_psi, lr, s_psi, ledger)


def example_44(config: dict) -> dict:
    """Study run: Example 4.4 for the nets of ``which``, ``passes`` passes (``dyn_mu``, ``static_lr``: probes)."""
    ledger = ledger_of(config)
    u = I.input_44(ledger.value("r_k"), ledger.value("samples"))
    y = I.record_chen(u)
    thresholds = (ledger.value("settle_threshold"),) + tuple(ledger.value("settle_probes"))
    out = {}
    for kind in config.get("which", ("dynamic", "static")):
        phi, psi = learners_44(kind, ledger, config.get("dyn_mu"), config.get("static_lr"))
        model, mse, ch = identify_44(phi, psi, y, u, config["passes"], ledger.value("delays_44"))
        out[kind] = {"mse": mse, "changes": ch, "passes": config["passes"],
                     "settled": {f"{t:g}": settled_pass(ch, t) for t in thresholds}, "solver": counters(model)}
    return out


# -- Examples 4.2 and 4.5 --------------------------------------------------------------------
def record_42(ledger=LEDGER):
    return I.record_417(ledger.value("samples_42"), ledger.value("period"), ledger.value("pd_42"),
                        ledger.value("reference_42"))


def models_42(dyn_mu=None, ledger=LEDGER) -> dict:
    ledger.values("plant_417", "steps_42")
    reg = Regressor(tuple(ledger.value("delays_42")[:2]), ledger.value("delays_42")[2])
    T = ledger.value("period")
    ledger.value("psi_scale_42")
    common = {"psi_scale": T * T / 2, "psi_min": ledger.value("psi_floor_42") * T * T / 2,
              "u_limit": ledger.value("u_limit_45")}
    dyn_mu = ledger.value("dyn_mu_41") if dyn_mu is None else dyn_mu
    nodes, (s_phi, s_psi), lr = ledger.value("nodes_42"), ledger.value("static_seeds"), ledger.value("static_mu_41")
    n = reg.n_inputs
    return {"dynamic": IdentificationModel(reg, reg, dynamic_learner(n, nodes["dynamic"][0], dyn_mu, ledger),
                                           dynamic_learner(n, nodes["dynamic"][1], dyn_mu, ledger), **common),
            "static": IdentificationModel(reg, reg, static_learner(n, nodes["static"][0], lr, s_phi, ledger),
                                          static_learner(n, nodes["static"][1], lr, s_psi, ledger), **common)}


def example_42(npasses: int, dyn_mu=None, which=("dynamic", "static"), ledger=LEDGER) -> dict:
    X, U = record_42(ledger)
    out = {"record": {"y_range": [float(X[:, 0].min()), float(X[:, 0].max())],
                      "u_range": [float(U.min()), float(U.max())]}}
    models = {k: v for k, v in models_42(dyn_mu, ledger).items() if k in which}
    for kind, model in models.items():
        out[kind] = curves(model, X, U, npasses)
        out[kind]["solver"] = counters(model)
        out["_" + kind + "_model"] = model
    return out


def track_417(model: IdentificationModel, omega: float, online: bool = True, ledger=LEDGER) -> dict:
    """Example 4.5: follow ``exp(-0.01 t) sin(w t)`` for 8 s from rest."""
    K, T = ledger.values("samples_42", "period")
    model = copy.deepcopy(model)
    t = np.arange(K + 1) * T
    yd = np.exp(-0.01 * t) * np.sin(omega * t)
    x = np.zeros(2)
    model.reset(list(x))
    ys, us = [0.0], []
    for k in range(K):
        model.evaluate()
        u = model.control(yd[k + 1])
        x = I.rk4_417(x, u, T)
        if not np.all(np.isfinite(x)):
            break
        model.observe(list(x), learn=online)
        ys.append(float(x[0]))
        us.append(u)
    e = yd[:len(ys)] - np.array(ys)
    done = len(ys) == K + 1
    return {"t": t.tolist(), "y_d": yd.tolist(), "y": ys, "u": us, "rms": _rms(e) if done else math.inf,
            "max": float(np.max(np.abs(e))) if done else math.inf, "floor_hits": model.floor_hits,
            "u_clips": model.u_clips, "solver": counters(model)}


def examples_42_45(config: dict) -> dict:
    """Study run: Example 4.2, then Example 4.5 with its nets (and, with ``probes``, without learning)."""
    ledger = ledger_of(config)
    ex42 = example_42(config["passes"], ledger=ledger)
    ex45, offline = [], []
    for w in ledger.value("omegas_45"):
        ex45.append({"omega": w, "dynamic": track_417(ex42["_dynamic_model"], w, ledger=ledger),
                     "static": track_417(ex42["_static_model"], w, ledger=ledger)})
        if config.get("probes"):
            offline.append({"omega": w, "dynamic": track_417(ex42["_dynamic_model"], w, False, ledger)["rms"],
                            "static": track_417(ex42["_static_model"], w, False, ledger)["rms"]})
    return {"example_42": _strip(ex42), "example_45": ex45, "offline_45": offline}


def _strip(d):
    """The run dicts without the model objects (keys starting with '_')."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if not k.startswith("_")}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def plan(npasses: dict, probes: bool, ledger=LEDGER) -> dict:
    """The study's runs by name (the probes' are in :mod:`.probes`)."""
    runs = {f"41_43 gain {g:g}": StudyRun(f"{HERE}:examples_41_43", {"gain": g, "passes": npasses["example_41"],
                                                                      "probes": probes})
            for g in ledger.value("gains_41")}
    runs["42_45"] = StudyRun(f"{HERE}:examples_42_45", {"passes": npasses["example_42"], "probes": probes})
    runs["44"] = StudyRun(f"{HERE}:example_44", {"passes": npasses["example_44"]})
    return runs
