"""The Chapter 5 reproduction (Sec. 5.3-5.5, Figs. 5.3-5.5, 5.10-5.17) as one command.

::

    python -m arm_studies.chapter5 --out docs/chapter5 --report docs/chapter5_report.md

runs the sliding-mode law ``vsc`` (:mod:`nn_controllers.vsc`) with the
in-process engine (the closed loop the ROS graph runs) and the simplified
second-order system of (5.13), and writes into ``--out`` the figures, and
``metrics.json`` (every run's numbers, every verdict, every probe);
``--report`` writes the page. Every verdict is computed from the measured
numbers by the ``claim_*`` functions; the paragraphs that explain a claim that
does not hold are printed only when it does not hold, with their numbers from
the probes. Nothing here tunes a scenario or a default: the runs use the
bundled parameter file of ``vsc`` with the overrides each experiment of the
dissertation names (p, c, lambda, adaptive), and the bundled NN_p weights.

Output is deterministic: no wall times are written.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from arm_interfaces.yaml_io import load_json
from stanford_arm_sim.metrics import ee_error
from stanford_arm_sim.scenario import load_scenario

from nn_controllers import sliding
from arm_runtime.engine import build_controllers, run_closed_loop
from nn_controllers.p_network import bundled_path
from arm_studies.common.tables import markdown_table
from arm_graph.plotting import _save_compact

PROG = "python -m arm_studies.chapter5"
COMMAND = f"{PROG} --out docs/chapter5 --report docs/chapter5_report.md"
T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")
BAND = 1e-3           # m: the settling band of the end-effector error
ORDER_OF = 10 ** -2.5  # "of the order of 1e-3 m": below 10^-2.5 m = 3.16 mm

# The simplified system (5.13): Fig. 5.5's dt = 0.1 s and p_max = 20; c_1 = 0.6 (Sec. 5.5.2).
SIMPLE = {"c1": 0.6, "dt": 0.1, "p_max": 20.0, "epsilon": 1e-3, "c_max": 20.0}
RHO_53 = (0.1, 1.0, 10.0)
RHO_54 = (0.3, 1.0, 20.0)
K_54 = (2, 10, 18, 50)
RHO_55 = (0.1, 0.3, 1.0, 3.0, 10.0, 20.0, 40.0)
SHARES = (0.5, 0.6, 0.7, 0.8, 0.9)
K_MAX = 50
CLOSE = 1.5           # Fig. 5.5 "curves stay very close": max/min dT across rho within this factor

ADAPTIVE_LINE = {"adaptive": True, "c": 0.6}
ADAPTIVE_INTEGRAL = {"surface": "integral", "adaptive": True, "lam": 0.3}
NN = {"gain_source": "nn"}
ALL_NN = {"gain_source": "nn", "source": "nn"}
NN_P_ROW, ALL_NN_ROW = "adaptive + NN_p", "adaptive, NN_a/NN_b + NN_p"
ADAPTIVE_ROWS = ("adaptive", NN_P_ROW, ALL_NN_ROW)
REGULATION = {
    "p=5, c=1": {"p": 5.0, "c": 1.0}, "p=5, c=5": {"p": 5.0, "c": 5.0},
    "p=1, c=1": {"p": 1.0, "c": 1.0}, "p=1, c=5": {"p": 1.0, "c": 5.0},
    "adaptive": ADAPTIVE_LINE,
}
LOAD = dict(REGULATION, **{NN_P_ROW: {**ADAPTIVE_LINE, **NN}, ALL_NN_ROW: {**ADAPTIVE_LINE, **ALL_NN}})
FOLLOWING = {"c=2.2, p=5": {"p": 5.0, "c": 2.2}, "adaptive": ADAPTIVE_LINE,
             NN_P_ROW: {**ADAPTIVE_LINE, **NN}, ALL_NN_ROW: {**ADAPTIVE_LINE, **ALL_NN}}
TRACKING = {"p=8, lam=15": {"surface": "integral", "p": 8.0, "lam": 15.0},
            "p=22, lam=3": {"surface": "integral", "p": 22.0, "lam": 3.0},
            "adaptive": ADAPTIVE_INTEGRAL, NN_P_ROW: {**ADAPTIVE_INTEGRAL, **NN},
            ALL_NN_ROW: {**ADAPTIVE_INTEGRAL, **ALL_NN}}
COMPARISON = ("mrac1", "computed_torque")
PROBE_P_LINE = 20.0   # probe: the schedule with p_line = p_max on the lines


# -- runs ---------------------------------------------------------------------------------
class Recorder:
    """A controller that keeps every step's diagnostics (the engine sees only joints/reset/step)."""

    def __init__(self, inner):
        self.inner, self.joints, self.rows = inner, inner.joints, []
        self.centralized = getattr(inner, "centralized", False)

    def reset(self, obs):
        self.inner.reset(obs)

    def step(self, obs):
        out = self.inner.step(obs)
        self.rows.append(out.diagnostics)
        return out

    def series(self, key) -> np.ndarray:
        return np.array([float(r[key]) for r in self.rows])


def run(scenario: str, controller: str, overrides: dict | None = None):
    ctrls = [Recorder(c) for c in build_controllers(controller, JOINTS, T, overrides=overrides)]
    log = run_closed_loop(load_scenario(scenario), ctrls)
    return log, ctrls


def settle_time(t, ee, band=BAND):
    above = np.flatnonzero(ee > band)
    if not len(above):
        return 0.0
    return None if above[-1] + 1 >= len(t) else float(t[above[-1] + 1])


def vsc_metrics(log, recs, event_time=None) -> dict:
    """The run's numbers (Definitions 5.1, 5.2 on the samples; chattering)."""
    ee = ee_error(log.position, log.ref_position)
    n = len(log.t) - 1
    out = {"status": log.status, "rms_ee": float(np.sqrt(np.mean(ee ** 2))), "max_ee": float(ee.max()),
           "final_ee": float(ee[-1]), "settle_time": settle_time(log.t, ee),
           "saturations": [int(x) for x in log.saturations],
           "u_total_variation": [sliding.total_variation(log.command[:n, i]) for i in range(3)]}
    if recs and recs[0].rows and "slope" in recs[0].rows[0]:   # a vsc run (MRAC reports an s too)
        joints = []
        for r in recs:
            s, p, w = r.series("s"), r.series("p"), r.series("w")
            k = sliding.reaching_sample(s)
            band = 2.0 * np.maximum(p, np.abs(w)) * T
            on = sliding.sliding_samples(s, band)
            after = n - (k if k is not None else n)
            inner = r.inner
            joints.append({
                "reaching_time": None if k is None else float(k * T),
                "sliding_share": float(on.sum() / after) if after else 0.0,
                "s_sign_changes_per_s": sliding.sign_changes_per_second(s, T),
                "lines": int(inner.lines), "final_slope": float(inner.slope),
                "planned": None if inner.schedule is None else {
                    "k": inner.schedule.k, "dT": inner.schedule.dT, "share": inner.schedule.share,
                    "rho0": inner.schedule.rho0},
                "b_floor_hits": int(inner.b_floor_hits), "nonfinite": int(inner.nonfinite)})
        out["joints"] = joints
        reach = [j["reaching_time"] for j in joints]
        out["reached"] = None if any(x is None for x in reach) else max(reach)
    if event_time is not None:
        ke = int(round(event_time / T))
        k0 = max(0, ke - int(round(0.3 / T)))
        out["rms_ee_before_event"] = float(np.sqrt(np.mean(ee[k0:ke] ** 2)))   # the 0.3 s before it
        out["max_ee_after_event"] = float(ee[ke:].max())
        out["rms_ee_after_event"] = float(np.sqrt(np.mean(ee[ke:] ** 2)))
    return out


def after_reaching(log, start: float) -> dict:
    ee = ee_error(log.position, log.ref_position)
    k = int(round(start / T))
    return {"from": start, "rms": float(np.sqrt(np.mean(ee[k:] ** 2))), "max": float(ee[k:].max())}


def disturbance_probe(recs, t0: float, t1: float) -> list[dict]:
    """Theorem 5.1's bound seen on the arm: v(k) = (s(k+1) - s(k))/T + w(k) on samples whose surface
    did not change; median and 95th percentile of |v| in [t0, t1) against the gain in force."""
    out = []
    for r in recs:
        s, w, slope, p = r.series("s"), r.series("w"), r.series("slope"), r.series("p")
        v = (s[1:] - s[:-1]) / T + w[:-1]
        same = slope[1:] == slope[:-1]
        k0, k1 = int(round(t0 / T)), int(round(t1 / T))
        sel = np.abs(v[k0:k1][same[k0:k1]])
        out.append({"median_v": float(np.median(sel)) if len(sel) else None,
                    "p95_v": float(np.percentile(sel, 95)) if len(sel) else None,
                    "median_p": float(np.median(p[k0:k1]))})
    return out


# -- the simplified system (Figs. 5.3-5.5, Theorem 5.2) ------------------------------------
def simple_schedules() -> dict:
    S = SIMPLE
    out = {}
    for rho in sorted(set(RHO_53 + RHO_54 + RHO_55)):
        rows = []
        for k in range(1, K_MAX + 1):
            sch = sliding.line_schedule(k, rho, S["c1"], S["dt"], S["p_max"], S["epsilon"], S["c_max"])
            rows.append({"k": k, "dT": sch.dT, "total": sch.total_time, "share": sch.share,
                         "slopes": list(sch.slopes)})
        out[rho] = rows
    return out


def chosen(rho: float, share: float):
    S = SIMPLE
    return sliding.choose_lines(rho, S["c1"], S["dt"], S["p_max"], S["epsilon"], share, K_MAX, S["c_max"])


def theorem_grid() -> dict:
    agree, total, clear_agree, clear_total = 0, 0, 0, 0
    for x10 in (0.1, 0.3, 1.0, 3.0):
        for c1, c2 in ((0.3, 0.6), (0.6, 1.2), (1.0, 3.0), (2.0, 6.0), (5.0, 10.0)):
            for p in (0.5, 1.0, 5.0, 20.0):
                lhs = math.log(x10 / SIMPLE["epsilon"]) / (c1 * c2)
                rhs = x10 / p
                t1 = sliding.total_time_one_line(x10, 0.0, c1, p, SIMPLE["epsilon"])
                t2 = sliding.total_time_one_line(x10, 0.0, c2, p, SIMPLE["epsilon"])
                ok = (t2 < t1) == sliding.theorem_5_2(x10, x10, c1, c2, p, SIMPLE["epsilon"])
                agree += ok
                total += 1
                if max(lhs, rhs) >= 2 * min(lhs, rhs):
                    clear_agree += ok
                    clear_total += 1
    return {"agree": agree, "total": total, "clear_agree": clear_agree, "clear_total": clear_total}


def schedule_end_probe() -> list[dict]:
    """Where the planned motion really ends: the schedule assumes rho_{i,1} = rho_{i+1,0}."""
    out = []
    for rho in RHO_55:
        sch = chosen(rho, 0.8)
        _, x1, x2, _ = sliding.simulate_schedule(sch, SIMPLE["p_max"], 1e-9, SIMPLE["c_max"])
        out.append({"rho0": rho, "k": sch.k, "final_rho": float(math.hypot(x1[-1], x2[-1])),
                    "ratio_to_epsilon": float(math.hypot(x1[-1], x2[-1]) / SIMPLE["epsilon"])})
    return out


# -- NN_a, NN_b on their training data (Fig. 5.7) --------------------------------------------
def identification_replay() -> dict:
    """The bundled NN_a, NN_b replayed (frozen) on the computed-torque record they were trained on:
    the predicted acceleration a^p + b^p u against the measured one, and b^p against 1/H_ii."""
    from arm_runtime.train_vsc import identification_data
    from nn_controllers.vsc_identifiers import JointIdentifier, load_identifiers
    from stanford_arm_sim.arm import StanfordArm

    data = identification_data()
    ids = load_identifiers()
    arm = StanfordArm()
    q_all = np.column_stack([data[j][0][:, 1] for j in JOINTS])
    inv_h = np.array([1.0 / np.diag(arm.mass_matrix(q)) for q in q_all])
    out = {}
    for i, name in enumerate(JOINTS):
        Y, U = data[name]
        ji = JointIdentifier(*ids[name], T)
        pred, b = [], []
        for k in range(len(U) - 1):
            ak, bk = ji.terms(Y[k, 1], Y[k, 2])
            pred.append(ak + bk * U[k])
            b.append(bk)
            ji.applied(U[k])
        pred, b = np.array(pred), np.array(b)
        meas = Y[1:, 0]
        out[name] = {"t": (np.arange(len(meas)) * T).tolist(), "measured": meas.tolist(), "predicted": pred.tolist(),
                     "b_nn": b.tolist(), "b_model": inv_h[:-1, i].tolist(),
                     "rms_measured": float(np.sqrt(np.mean(meas ** 2))),
                     "rms_error": float(np.sqrt(np.mean((meas - pred) ** 2))),
                     "mean_b_nn": float(b.mean()), "mean_b_model": float(inv_h[:-1, i].mean())}
    return out


def fig_5_7(rep, path):
    fig = Figure(figsize=(11, 6))
    for i, j in enumerate(JOINTS):
        r = rep[j]
        ax = fig.add_subplot(2, 3, i + 1)
        ax.plot(r["t"], r["measured"], lw=0.8, color="k", label="measured y''")
        ax.plot(r["t"], r["predicted"], lw=0.8, color="tab:red", label="a^p + b^p u (NN_a, NN_b)")
        ax.set(title=j, xlabel="t (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        ax = fig.add_subplot(2, 3, i + 4)
        ax.plot(r["t"], r["b_nn"], lw=0.8, color="tab:red", label="b^p (NN_b)")
        ax.plot(r["t"], r["b_model"], lw=0.8, color="k", label="1 / H_ii")
        ax.set(xlabel="t (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 5.7: NN_a, NN_b on the computed-torque training record (4 s reference)")
    fig.tight_layout()
    _save_compact(fig, path)


def fig_id_learning(meta, path):
    fig = Figure(figsize=(6, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    for j, c in sorted(meta["mse_per_pass"].items()):
        ax.plot(range(len(c)), c, marker=".", lw=0.8, label=j)
    ax.set(title="NN_a, NN_b: prediction MSE of y'' per pass", xlabel="pass", yscale="log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save_compact(fig, path)


# -- claims ---------------------------------------------------------------------------------
def verdict(oks: list[bool]) -> str:
    if oks and all(oks):
        return "confirmed"
    return "partly confirmed" if any(oks) else "not confirmed"


def _mm(x):
    return "n/a" if x is None else f"{1e3 * x:.3f} mm"


def claim_fig53(sim) -> dict:
    oks, parts = [], []
    for rho in RHO_53:
        tot = [r["total"] for r in sim[rho]]
        mono = all(b <= a + 1e-12 for a, b in zip(tot, tot[1:]))
        kmin = int(np.argmin(tot)) + 1
        oks.append(mono)
        parts.append(f"rho0 = {rho:g}: T(1) = {tot[0]:.2f} s, least T = {min(tot):.2f} s at k = {kmin}, "
                     f"T(50) = {tot[-1]:.2f} s")
    return {"id": "S1", "text": "Fig. 5.3: the larger k, the smaller the total time T = k dT + (k-1) dt.",
            "verdict": verdict(oks), "numbers": "; ".join(parts)}


def claim_fig55(sim) -> dict:
    def spread(k):
        v = [sim[rho][k - 1]["dT"] for rho in RHO_55]
        return max(v) / min(v)

    s2, s50 = spread(2), spread(K_MAX)
    return {"id": "S2", "text": f"Fig. 5.5: although rho0 varies widely ({RHO_55[0]:g} to {RHO_55[-1]:g}), the "
            f"dT(k) curves stay very close as k grows (here: within a factor {CLOSE} at k = {K_MAX}).",
            "verdict": verdict([s50 < s2, s50 <= CLOSE]),
            "numbers": f"max/min of dT across rho0: {s2:.2f} at k = 2, {s50:.2f} at k = {K_MAX}"}


def claim_theorem(grid) -> dict:
    ok = grid["clear_agree"] == grid["clear_total"]
    return {"id": "S3", "text": "Theorem 5.2 (5.17): the steeper line reaches the epsilon neighbourhood first iff "
            "ln(rho0/eps)/(c1 c2) > x10/p.", "verdict": verdict([ok, grid["agree"] == grid["total"]]),
            "numbers": f"exact flows agree with (5.17) in {grid['agree']}/{grid['total']} cases, "
                       f"{grid['clear_agree']}/{grid['clear_total']} where its two sides differ by 2x or more"}


def claim_schedule_end(probe) -> dict:
    oks = [p["final_rho"] <= SIMPLE["epsilon"] * 1.000001 for p in probe]
    worst = max(p["ratio_to_epsilon"] for p in probe)
    ratios = ", ".join(f"{p['ratio_to_epsilon']:.1f}" for p in probe)
    rhos = ", ".join(f"{p['rho0']:g}" for p in probe)
    return {"id": "S4", "text": "The planned k lines of (5.19)-(5.20) bring the simplified system within epsilon of "
            "the origin.", "verdict": verdict(oks),
            "numbers": f"final distance / epsilon: {ratios} (rho0 = {rhos}; worst {worst:.1f})"}


def claim_regulation_fastest(reg) -> dict:
    times = {k: v["settle_time"] for k, v in reg.items()}
    a = times["adaptive"]
    others = [v for k, v in times.items() if k != "adaptive"]
    ok = a is not None and all(o is None or a < o for o in others)
    txt = ", ".join(f"{k}: {'never' if v is None else f'{v:.2f} s'}" for k, v in times.items())
    return {"id": "R1", "text": "Regulation (Figs. 5.10-5.11): the adaptive slope and gain bring the tool to the goal "
            f"faster than the four fixed (p, c) (time to stay within {BAND * 1e3:g} mm).",
            "verdict": verdict([ok]), "numbers": txt}


def claim_two_lines(reg) -> dict:
    ks = [j["lines"] for j in reg["adaptive"]["joints"]]
    return {"id": "R2", "text": "With e = 80 %, k = 2 sliding lines for these initial conditions.",
            "verdict": verdict([k == 2 for k in ks]), "numbers": f"k per joint: {ks}"}


def claim_share(reg) -> dict:
    sh = [j["sliding_share"] for j in reg["adaptive"]["joints"]]
    return {"id": "R3", "text": "The adaptive run slides (Definition 5.1) for at least e = 80 % of the time after "
            "first reaching its line (Definition 5.2).", "verdict": verdict([s >= 0.8 for s in sh]),
            "numbers": "share per joint: " + ", ".join(f"{100 * s:.0f} %" for s in sh)}


def claim_chattering(reg) -> dict:
    oks, parts = [], []
    for c in (1, 5):
        big, small = reg[f"p=5, c={c}"], reg[f"p=1, c={c}"]
        tb, ts = sum(big["u_total_variation"]), sum(small["u_total_variation"])
        oks.append(tb > ts)
        parts.append(f"c = {c}: TV(u) {tb:.0f} (p = 5) vs {ts:.0f} (p = 1)")
    return {"id": "R4", "text": "Large gains chatter more (Sec. 5.2): p = 5 gives a larger total variation of u "
            "than p = 1 on the same line.", "verdict": verdict(oks), "numbers": "; ".join(parts)}


def claim_load(load) -> dict:
    before = load["adaptive"]["max_ee_after_event"]
    fixed = {k: v["max_ee_after_event"] for k, v in load.items() if k not in ADAPTIVE_ROWS}
    oks = []
    for row in (NN_P_ROW, ALL_NN_ROW):
        nn = load[row]["max_ee_after_event"]
        oks.append(nn < before and all(nn < f for f in fixed.values()))
    return {"id": "L1", "text": "Robustness to the unknown 5.4 kg load at t = 2 s (Fig. 5.12): after NN training the "
            "adaptive law keeps the tool closer to the goal than before training and than the fixed (p, c).",
            "verdict": verdict(oks),
            "numbers": "max EE error after the grasp: " + ", ".join(f"{k} {_mm(load[k]['max_ee_after_event'])}"
                                                                     for k in load)}


def claim_following(fol) -> dict:
    c = fol["c=2.2, p=5"]["after_reaching"]["rms"]
    oks = [fol[k]["after_reaching"]["rms"] < c for k in ADAPTIVE_ROWS]
    return {"id": "M1", "text": "Model following (5.26): the adaptive law follows the sinusoidal reference models "
            "more closely than the constant slope c = 2.2.", "verdict": verdict(oks),
            "numbers": "RMS EE error after reaching: " + ", ".join(f"{k} {_mm(fol[k]['after_reaching']['rms'])}"
                                                                 for k in fol)}


def claim_order(tr) -> dict:
    oks, parts = [], []
    for key in (ALL_NN_ROW, NN_P_ROW, "adaptive"):
        m = tr[key]["after_reaching"]
        oks.append(m["max"] <= ORDER_OF and m["rms"] <= ORDER_OF)
        parts.append(f"{key}: RMS {_mm(m['rms'])}, max {_mm(m['max'])} from t = {m['from']:.2f} s")
    return {"id": "T1", "text": "Tracking (Fig. 5.16): the adaptive scheme's errors are of the order of 1e-3 m "
            f"(stated here: RMS and max end-effector error after the reaching phase below 10^-2.5 m = "
            f"{ORDER_OF * 1e3:.2f} mm).", "verdict": verdict(oks), "numbers": "; ".join(parts)}


def claim_tracking_best(tr) -> dict:
    fixed = {k: tr[k]["after_reaching"]["rms"] for k in ("p=8, lam=15", "p=22, lam=3")}
    oks = [tr[a]["after_reaching"]["rms"] < min(fixed.values()) for a in ADAPTIVE_ROWS]
    return {"id": "T2", "text": "Tracking: the adaptive scheme beats the fixed (p, lambda) = (8, 15) and (22, 3).",
            "verdict": verdict(oks),
            "numbers": ", ".join(f"{k} {_mm(tr[k]['after_reaching']['rms'])}" for k in tr) + " (RMS after reaching)"}


# -- figures ---------------------------------------------------------------------------------
COLORS = {"p=5, c=1": "tab:blue", "p=5, c=5": "tab:orange", "p=1, c=1": "tab:green", "p=1, c=5": "tab:red",
          "adaptive": "black", NN_P_ROW: "tab:purple", ALL_NN_ROW: "tab:brown", "c=2.2, p=5": "tab:blue",
          "p=8, lam=15": "tab:blue", "p=22, lam=3": "tab:orange", "mrac1": "tab:olive",
          "computed_torque": "tab:gray"}


def fig_5_3(sim, path):
    fig = Figure(figsize=(7, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for rho in RHO_53:
        ax.plot([r["k"] for r in sim[rho]], [r["total"] for r in sim[rho]], label=f"rho0 = {rho:g}")
    ax.set(xlabel="k (number of sliding lines)", ylabel="total time T = k dT + (k-1) dt (s)", yscale="log",
           title="Fig. 5.3: total time against k (dt = 0.1 s, p_max = 20, c1 = 0.6)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    _save_compact(fig, path)


def fig_5_4(path):
    fig = Figure(figsize=(10, 8))
    for i, k in enumerate(K_54):
        ax = fig.add_subplot(2, 2, i + 1)
        for rho in RHO_54:
            sch = sliding.line_schedule(k, rho, SIMPLE["c1"], SIMPLE["dt"], SIMPLE["p_max"], SIMPLE["epsilon"],
                                        SIMPLE["c_max"])
            _, x1, x2, _ = sliding.simulate_schedule(sch, SIMPLE["p_max"], 1e-9, SIMPLE["c_max"])
            ax.plot(x1 / rho, x2 / rho, lw=1, label=f"rho0 = {rho:g}")
        ax.set(title=f"k = {k}", xlabel="x1 / rho0", ylabel="x2 / rho0")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 5.4: phase-plane trajectories with the slope stepped up (scaled by rho0)")
    fig.tight_layout()
    _save_compact(fig, path)


def fig_5_5(sim, path):
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    ks = np.arange(1, K_MAX + 1)
    for rho in RHO_55:
        ax.plot(ks, [r["dT"] for r in sim[rho]], lw=1, label=f"rho0 = {rho:g}")
    for e in SHARES:
        ax.plot(ks[1:], [sliding.share_dT(int(k), e, SIMPLE["dt"]) for k in ks[1:]], "k--", lw=0.7)
        ax.annotate(f"e = {e:g}", (ks[-1], sliding.share_dT(K_MAX, e, SIMPLE["dt"])), fontsize=7)
    ax.set(xlabel="k", ylabel="dT (s)", yscale="log", title="Fig. 5.5: dT against k; dashed: share e reached")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save_compact(fig, path)


def fig_phase(runs, joint, path, title, groups):
    fig = Figure(figsize=(4.2 * len(groups), 4))
    for i, names in enumerate(groups):
        ax = fig.add_subplot(1, len(groups), i + 1)
        for name in names:
            log = runs[name][0]
            e1 = log.ref_position[:, joint] - log.position[:, joint]
            e2 = log.ref_velocity[:, joint] - log.velocity[:, joint]
            ax.plot(e1, e2, lw=0.8, color=COLORS.get(name), label=name)
        ax.set(xlabel=f"e{joint + 1},1", ylabel=f"e{joint + 1},2")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    _save_compact(fig, path)


def fig_errors(runs, path, title, event=None):
    fig = Figure(figsize=(9, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for name, (log, _) in runs.items():
        ax.plot(log.t, np.maximum(ee_error(log.position, log.ref_position), 1e-7), lw=0.9,
                color=COLORS.get(name), label=name)
    if event is not None:
        ax.axvline(event, color="tab:purple", lw=0.8, ls=":")
    ax.axhline(ORDER_OF, color="k", lw=0.5, ls="--")
    ax.set(xlabel="t (s)", ylabel="end-effector error (m)", yscale="log", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    _save_compact(fig, path)


def fig_velocity(log, path, title):
    fig = Figure(figsize=(8, 3.5))
    ax = fig.add_subplot(1, 1, 1)
    for i, j in enumerate(JOINTS):
        ax.plot(log.t, log.ref_velocity[:, i] - log.velocity[:, i], lw=0.8, label=j)
    ax.set(xlabel="t (s)", ylabel="velocity error e_i,2", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save_compact(fig, path)


def fig_learning(meta, path):
    curves = meta["curves"]
    fig = Figure(figsize=(11, 3.6))
    for i, (key, label) in enumerate((("general_mse", "NN_p general learning: MSE per epoch"),
                                      ("nn_error_mse", "NN_error: MSE per epoch"),
                                      ("specialized_rms_e_o", "specialized learning: RMS e_o per task pass"))):
        ax = fig.add_subplot(1, 3, i + 1)
        for j, c in sorted(curves[key].items()):
            ax.plot(range(len(c)), c, marker=".", lw=0.8, label=j)
        ax.set(title=label, xlabel="epoch" if i < 2 else "pass (regulation, tracking alternate)", yscale="log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    _save_compact(fig, path)


# -- the page ----------------------------------------------------------------------------------
def _table(header, rows) -> str:
    return markdown_table(header, rows)


def _t(x):
    return "never" if x is None else f"{x:.2f}"


def run_table(metrics: dict, after_event: bool = False, after_reach: bool = False) -> str:
    header = ["run", "RMS EE", "max EE", "final EE", f"settled ({BAND * 1e3:g} mm), s"]
    if after_event:
        header += ["max EE after grasp"]
    if after_reach:
        header += ["from (s)", "RMS after reaching", "max after reaching"]
    header += ["reaching time per joint (s)", "lines k", "sliding share", "sign changes of s /s", "TV(u)"]
    rows = []
    for name, m in metrics.items():
        row = [name, _mm(m["rms_ee"]), _mm(m["max_ee"]), _mm(m["final_ee"]), _t(m["settle_time"])]
        if after_event:
            row.append(_mm(m.get("max_ee_after_event")))
        if after_reach:
            ar = m["after_reaching"]
            row += [f"{ar['from']:.2f}", _mm(ar["rms"]), _mm(ar["max"])]
        js = m.get("joints")
        if js:
            row += [" / ".join(_t(j["reaching_time"]) for j in js), " / ".join(str(j["lines"]) for j in js),
                    " / ".join(f"{100 * j['sliding_share']:.0f} %" for j in js),
                    " / ".join(f"{j['s_sign_changes_per_s']:.0f}" for j in js)]
        else:
            row += ["-", "-", "-", "-"]
        row.append(" / ".join(f"{x:.0f}" for x in m["u_total_variation"]))
        rows.append(row)
    return _table(header, rows)


def report(res: dict, figdir: str) -> str:
    claims = res["claims"]
    L = ["# Chapter 5: sliding-mode control with NN-chosen gain and slope", "",
         "Sec. 5.3 - 5.5 of the dissertation (Figs. 5.3 - 5.5, 5.10 - 5.17), measured with this implementation. "
         "Generated, not written: the verdicts are computed from the runs by `arm_studies/chapter5.py` "
         "(`claim_*`); rerunning the command regenerates this page, the figures and `metrics.json` identically. "
         "Only the paragraphs that explain a claim that does not hold are hand-written, with their numbers filled "
         "in from the probes, and they are printed only when it does not hold.", "",
         "Regenerate (from the repository root; about a minute):", "", "```", COMMAND, "```", "",
         "## Inputs", "",
         "- Law: `vsc` (`nn_controllers/vsc.py`), the bundled `nn_controllers/config/vsc.yaml` with the "
         "overrides each run names. Errors are e = reference - plant; line (5.12) s = c e1 + e2, integral "
         "surface (5.11) s = e2 + 2 lam e1 + lam^2 int e1, reaching law (5.6) s' = -p sgn(s), control (5.7). "
         "a^p, b^p from the Pinocchio model of the bare arm with computed torque's 10 % inertia error "
         "(`source: model`), or from NN_a, NN_b, Chapter 4's dynamical networks (`source: nn`, rows "
         f"*{ALL_NN_ROW}*; below).",
         "- Adaptive runs: Sec. 5.3.2's schedule - reach the shallow line c1 = 0.6 (lam1 = 0.3 on the "
         "integral surface) with p_max = 20, plan k lines and dT by (5.18)-(5.20) for e = 80 %, slide with "
         "p_line = 1, push for dt = 0.1 s with p_max between lines.",
         "- NN_p runs (`gain_source: nn`): the bundled weights `nn_controllers/config/vsc_nn_p.json`, made by "
         "`python -m arm_runtime.train_vsc` (general then specialized learning, Fig. 5.6; learning curves "
         "below). NN_p is the static MLP of Chapter 3 (it was built before the Chapter 4 network was "
         "available; NN_a and NN_b are dynamical networks). NN_p was trained with the model-based a^p, b^p and is "
         "used unchanged with NN_a, NN_b.",
         "- Scenarios (`stanford_arm_sim/scenarios/`): `vsc_regulation` and `vsc_regulation_load` (the goal "
         "(0.3, 0.5, 0.5) m from the reachable start (0.5, 0.2, 0.9) m; the dissertation's (0.1, 0.1, 0.1) m "
         "is out of reach, docs/decisions.md), `vsc_model_following`, `vsc_tracking`.",
         f"- Plant: T = {T} s, RK4 step 0.0025 s, in-process engine (the loop the ROS graph runs).", "",
         "## Definitions", "",
         "- End-effector (EE) error |p(y_d) - p(y)|; *settled*: the first instant after which it stays below "
         f"{BAND * 1e3:g} mm.",
         "- *Reaching time* (Definition 5.2): the first sample at which s has changed sign (or is zero). "
         "*Sliding* (Definition 5.1) at sample k: after the reaching time and |s| <= 2 max(p, |w|) T (a sampled "
         "reaching law keeps s within about p T of zero, not at zero); the *sliding share* is the fraction of "
         "the samples after the reaching time that slide.",
         "- Chattering: sign changes of s per second; total variation TV(u) = sum |u(k+1) - u(k)| (N m, N).",
         "- *After reaching*: from the latest reaching time of the three joints in that run (comparison "
         "controllers without s: from the adaptive run's).",
         "- Verdict: *confirmed* if the claim holds in every case, *partly confirmed* in some, *not confirmed* "
         "in none.", "",
         "## Verdicts", "",
         _table(["claim", "verdict", "numbers"],
                [[f"({c['id']}) {c['text']}", f"**{c['verdict']}**", c["numbers"]] for c in claims]), ""]
    L += ["## The simplified system (Figs. 5.3 - 5.5, Theorem 5.2)", "",
          f"x1' = x2, x2' = -p sgn(s) - c x2 (5.13), with dt = {SIMPLE['dt']} s, p_max = {SIMPLE['p_max']:g}, "
          f"c1 = {SIMPLE['c1']}, epsilon = {SIMPLE['epsilon']:g}, slopes at most {SIMPLE['c_max']:g}. "
          "dT is the fixed point of Steps 1-4 (found by bisection); a push ends early on the steepest line.", "",
          f"![Fig. 5.3]({figdir}/fig5_3.png)", "", f"![Fig. 5.4]({figdir}/fig5_4.png)", "",
          f"![Fig. 5.5]({figdir}/fig5_5.png)", "",
          "The k chosen for e (the most lines whose share is at least e):", "",
          _table(["rho0"] + [f"e = {e:g}" for e in SHARES],
                 [[f"{rho:g}"] + [f"k = {res['chosen'][str(rho)][str(e)]['k']}, dT = "
                                  f"{res['chosen'][str(rho)][str(e)]['dT']:.3f} s" for e in SHARES]
                  for rho in RHO_55]), ""]
    reg = res["regulation"]
    L += ["## Regulation (Figs. 5.10 - 5.12)", "", run_table(reg), "",
          f"![Fig. 5.10]({figdir}/fig5_10_phase_joint3.png)", "", f"![Fig. 5.11]({figdir}/fig5_11_errors.png)", "",
          f"![Fig. 5.11b]({figdir}/fig5_11b_velocity.png)", "",
          "With the unknown 5.4 kg load grasped at t = 2 s:", "", run_table(res["load"], after_event=True), "",
          f"![Fig. 5.12]({figdir}/fig5_12_load_phase.png)", "", f"![load errors]({figdir}/fig5_12_errors.png)", ""]
    L += ["## Model following (5.26, Figs. 5.13 - 5.14)", "", run_table(res["following"], after_reach=True), "",
          f"![Fig. 5.13]({figdir}/fig5_13_errors.png)", "", f"![Fig. 5.14]({figdir}/fig5_14_phase.png)", ""]
    L += ["## Tracking (Figs. 5.15 - 5.17) and the comparison row", "",
          "2 s motion from an initial mismatch, 5.4 kg grasped at t = 0.6 s, integral surface (5.11). MRAC "
          "control 1 and computed torque (10 % inertia error, bundled parameters) run the same task.", "",
          run_table(res["tracking"], after_event=True, after_reach=True), "",
          "Ranked by RMS EE error after reaching: " + ", ".join(
              f"{i + 1}. {k} ({_mm(v['after_reaching']['rms'])})" for i, (k, v) in enumerate(
                  sorted(res["tracking"].items(), key=lambda kv: kv[1]["after_reaching"]["rms"]))) + ".", "",
          f"![Fig. 5.16]({figdir}/fig5_16_errors.png)", "", f"![Fig. 5.17]({figdir}/fig5_17_phase.png)", ""]
    idn = res["identification"]
    L += ["## NN_a, NN_b (Sec. 5.5.1, Fig. 5.7)", "",
          f"Per joint the Chapter 4 identification model with two dynamical networks (hidden nodes "
          f"{', '.join(map(str, idn['meta']['hidden']))}; Table 4.1 delays), y''(k) = a^p + b^p u(k), trained by "
          f"series-parallel LMS (mu = {idn['meta']['mu']}, {idn['meta']['passes']} passes) on computed torque along "
          "the 4 s reference `vsc_identification`; the torque in units of its RMS. Replayed frozen on that record:",
          "", _table(["joint", "MSE first / last pass", "RMS measured y''", "RMS prediction error",
                      "mean b^p (NN_b)", "mean 1/H_ii (model)"],
                     [[j, f"{idn['meta']['mse_per_pass'][j][0]:.3g} / {idn['meta']['mse_per_pass'][j][-1]:.3g}",
                       f"{r['rms_measured']:.3g}", f"{r['rms_error']:.3g}", f"{r['mean_b_nn']:.3f}",
                       f"{r['mean_b_model']:.3f}"] for j, r in idn["replay"].items()]), "",
          f"![Fig. 5.7]({figdir}/fig5_7_identification.png)", "", f"![NN_a, NN_b learning]({figdir}/nn_ab_learning.png)",
          ""]
    meta = res["nn_p"]
    L += ["## NN_p training (Fig. 5.6)", "",
          f"Per joint a {'-'.join(map(str, meta['sizes']))} MLP; general learning {meta['general_epochs']} epochs "
          f"(back-propagation, mu = {meta['general_lr']}) on {meta['samples']['joint_1']} samples per joint of "
          "the 4 s training reference with a random excitation over [-p_max, p_max]; NN_error the same on a "
          f"tenth of that range; specialized learning {meta['specialized_passes']} passes over the regulation "
          f"and tracking tasks (mu = {meta['specialized_lr']}). Regenerate and check byte for byte: "
          "`python -m arm_runtime.train_vsc --check`.", "", f"![learning curves]({figdir}/nn_p_learning.png)", ""]
    L += ["## Probes", "", "They change no verdict; they explain the ones that differ from the dissertation.", ""]
    pr = res["probes"]
    L += ["**Theorem 5.1 on the arm.** The disturbance v = (s(k+1) - s(k))/T + w(k) that the gain must exceed "
          "(5.10), median and 95th percentile of |v| per joint, with the gain in force:", "",
          _table(["run", "window", "median v (1/2/3)", "95 % v (1/2/3)", "median p (1/2/3)"],
                 [[r["run"], r["window"], " / ".join(f"{j['median_v']:.2f}" for j in r["joints"]),
                   " / ".join(f"{j['p95_v']:.2f}" for j in r["joints"]),
                   " / ".join(f"{j['median_p']:.1f}" for j in r["joints"])] for r in pr["disturbance"]]), "",
          f"**The schedule with p_line = p_max = {PROBE_P_LINE:g}** (the gain on the lines as large as the "
          "bound allows):", "",
          _table(["task", "RMS EE", "max EE after the event", "RMS after reaching", "max after reaching",
                  "TV(u)"],
                 [[k, _mm(v["rms_ee"]), _mm(v.get("max_ee_after_event")), _mm(v["after_reaching"]["rms"]),
                   _mm(v["after_reaching"]["max"]), " / ".join(f"{x:.0f}" for x in v["u_total_variation"])]
                  for k, v in pr["p_line_max"].items()]), "",
          "**Where the planned schedule ends** (S4): the simplified system driven through the k lines chosen for "
          "e = 80 %: " + ", ".join(f"rho0 = {p['rho0']:g}: k = {p['k']}, final distance {p['final_rho']:.4f}"
                                   for p in pr["schedule_end"]) + ".", ""]
    L += explanations(res)
    return "\n".join(L).rstrip() + "\n"


def explanations(res) -> list[str]:
    by = {c["id"]: c for c in res["claims"]}
    out = []

    def failed(i):
        return by[i]["verdict"] != "confirmed"

    if any(failed(i) for i in by):
        out += ["## Why some claims do not hold", ""]
    if failed("S1"):
        out += ["- **S1.** T = k dT + (k - 1) dt contains one push of dt per extra line; once the lines are as "
                "steep as allowed, dT cannot fall further and each extra line adds dt, so T has a least value "
                "at a moderate k (table S1) instead of falling for ever. The dissertation's Fig. 5.3 stops at "
                "k where this has not yet set in, or let the slopes grow without bound.", ""]
    if failed("S4"):
        w = max(p["ratio_to_epsilon"] for p in res["probes"]["schedule_end"])
        out += [f"- **S4.** The planning formula assumes rho_(i,1) = rho_(i+1,0) (\"reasonable when dt is "
                f"small\"), but a push with p_max = 20 for up to 0.1 s changes x2 by up to 2, which moves the "
                f"state outwards along the new line: the planned motion ends up to {w:.1f} epsilon from the "
                "origin instead of within epsilon.", ""]
    if failed("S2"):
        out += ["- **S2.** The dT(k) curves do come together as k grows (the spread across rho0 falls by a factor "
                "of several), but a factor remains: dT = ln(rho0/eps) / sum c_i keeps the ln(rho0) of the start, "
                "and once the slopes are capped every curve falls like 1/k from its own ln(rho0/eps).", ""]
    if failed("S3"):
        g = res["simple"]["theorem_5_2"]
        out += [f"- **S3.** (5.17) is derived with rho10 = rho20 (both lines reached at the same distance), an "
                f"approximation: it fails in {g['total'] - g['agree']} of {g['total']} grid cases, all where its "
                "two sides are within a factor 2 of each other.", ""]
    if failed("L1") or failed("T1") or failed("T2"):
        pr = res["probes"]
        tr, pm = res["tracking"], pr["p_line_max"]
        dist = {r["run"] + r["window"]: r["joints"] for r in pr["disturbance"]}
        after = dist["tracking, adaptive[0.6, 2) s"]
        out += ["- **L1, T1, T2.** Two causes, both measured. (i) Theorem 5.1: after the grasp the disturbance "
                f"|v| on joints 2 and 3 (median {after[1]['median_v']:.1f} and {after[2]['median_v']:.1f} in "
                "tracking; the load's weight on the boom and along the prismatic joint, which the model-based "
                "a^p does not know) is far above p_line = 1, so (5.10) fails and the joints leave their surface. "
                f"With p_line = p_max = {PROBE_P_LINE:g} the largest EE error after the grasp falls to "
                f"{_mm(pm['tracking']['max_ee_after_event'])} (tracking) and "
                f"{_mm(pm['regulation + load']['max_ee_after_event'])} (regulation), at a total variation of u "
                "several times larger. (ii) The schedule starts on the shallow surface lam1 = 0.3 and stays on it "
                f"for dT, so the initial mismatch decays slowly: in the 0.3 s before the grasp the adaptive run's "
                f"RMS EE error is {_mm(tr['adaptive']['rms_ee_before_event'])} against "
                f"{_mm(tr['p=8, lam=15']['rms_ee_before_event'])} for (8, 15), and the p_line = p_max probe "
                f"still has a max of {_mm(pm['tracking']['after_reaching']['max'])} after reaching (the "
                "reaching time of Definition 5.2 is one sample here: p_max reaches the shallow surface at once). NN_p (a static MLP "
                "inverse of w -> s' from one sample's residual, not the dissertation's dynamical network) "
                "changes the largest EE error after the grasp from "
                f"{_mm(tr['adaptive']['max_ee_after_event'])} to {_mm(tr[NN_P_ROW]['max_ee_after_event'])} "
                f"(tracking) and from {_mm(res['load']['adaptive']['max_ee_after_event'])} to "
                f"{_mm(res['load'][NN_P_ROW]['max_ee_after_event'])} (regulation).", ""]
        rp = res["identification"]["replay"]
        low = [j for j, r in rp.items() if r["mean_b_nn"] < r["mean_b_model"]]
        out += ["- **The NN_a/NN_b rows.** The identified b^p is not the model's: mean NN_b output against "
                "1/H_ii " + ", ".join(f"{j} {r['mean_b_nn']:.3f} vs {r['mean_b_model']:.3f}" for j, r in rp.items())
                + f"; where it is low ({', '.join(low) or 'none'}) u = (...)/b^p is too large by that ratio "
                "(saturated samples per joint in tracking: "
                f"{res['tracking'][ALL_NN_ROW]['saturations']}), and a^p carries an RMS prediction error of "
                + ", ".join(f"{r['rms_error']:.2f}" for r in rp.values()) + " (rad/s^2, m/s^2) on the training "
                "record itself, a disturbance of the size of p_line." + _least_excited(res), ""]
    if failed("R1") or failed("R3"):
        out += ["- **R1, R3.** The adaptive schedule reaches the shallow line c1 = 0.6 within a few samples "
                "(a large p_max from rest), then spends dT on it: the early part of the motion is slow, and the "
                "pushes between lines, which last up to dt, are counted as not sliding.", ""]
    if failed("M1"):
        f = res["following"]
        out += ["- **M1.** " + ", ".join(f"{k}: {_mm(f[k]['after_reaching']['rms'])}" for k in f) + ". NN_p's "
                "specialized learning saw only the regulation and tracking tasks, and its general learning only "
                "the training reference: model following is a task it was not trained on. The model-based "
                "adaptive row shows the schedule itself.", ""]
    return out


def _least_excited(res) -> str:
    """A sentence if the joint with the least torque in the training record is the one NN_b gets worst."""
    idn = res["identification"]
    scales = idn["meta"]["u_scale"]
    off = {j: abs(r["mean_b_nn"] / r["mean_b_model"] - 1.0) for j, r in idn["replay"].items()}
    least, worst = min(scales, key=scales.get), max(off, key=off.get)
    if least != worst:
        return ""
    return (f" Computed torque along the one training reference excites {least}'s input least (torque RMS "
            f"{scales[least]:.1f} against {', '.join(f'{v:.1f}' for j, v in scales.items() if j != least)}), "
            f"and that is where NN_b is furthest off ({100 * off[least]:.0f} %).")


# -- main ------------------------------------------------------------------------------------------
def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def compute(out: Path, figdir: str = "chapter5") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    sim = simple_schedules()
    grid = theorem_grid()
    end_probe = schedule_end_probe()
    chosen_k = {str(rho): {str(e): {"k": chosen(rho, e).k, "dT": chosen(rho, e).dT} for e in SHARES}
                for rho in RHO_55}
    fig_5_3(sim, out / "fig5_3.png")
    fig_5_4(out / "fig5_4.png")
    fig_5_5(sim, out / "fig5_5.png")

    reg_runs = {k: run("vsc_regulation", "vsc", v) for k, v in REGULATION.items()}
    reg = {k: vsc_metrics(*r) for k, r in reg_runs.items()}
    fig_phase(reg_runs, 2, out / "fig5_10_phase_joint3.png", "Fig. 5.10: joint 3 phase plane (regulation)",
              [("p=5, c=1", "p=5, c=5"), ("p=1, c=1", "p=1, c=5"), ("adaptive",)])
    fig_errors(reg_runs, out / "fig5_11_errors.png", "Fig. 5.11a: end-effector error, regulation")
    fig_velocity(reg_runs["adaptive"][0], out / "fig5_11b_velocity.png", "Fig. 5.11b: velocity errors, adaptive")

    load_runs = {k: run("vsc_regulation_load", "vsc", v) for k, v in LOAD.items()}
    load = {k: vsc_metrics(*r, event_time=2.0) for k, r in load_runs.items()}
    fig_phase(load_runs, 2, out / "fig5_12_load_phase.png",
              "Fig. 5.12: joint 3 phase plane, 5.4 kg load at t = 2 s: before / after NN training",
              [("p=5, c=5", "p=1, c=5", "adaptive"), (NN_P_ROW, ALL_NN_ROW)])
    fig_errors(load_runs, out / "fig5_12_errors.png", "End-effector error, regulation with the load at t = 2 s",
               event=2.0)

    fol_runs = {k: run("vsc_model_following", "vsc", v) for k, v in FOLLOWING.items()}
    fol = {k: vsc_metrics(*r) for k, r in fol_runs.items()}
    for k, (log, _) in fol_runs.items():
        fol[k]["after_reaching"] = after_reaching(log, fol[k]["reached"] or 0.0)
    fig_errors(fol_runs, out / "fig5_13_errors.png", "Fig. 5.13: end-effector error, model following (5.26)")
    fig_phase(fol_runs, 2, out / "fig5_14_phase.png", "Fig. 5.14: joint 3 phase plane, model following",
              [("c=2.2, p=5",), ADAPTIVE_ROWS])

    tr_runs = {k: run("vsc_tracking", "vsc", v) for k, v in TRACKING.items()}
    tr = {k: vsc_metrics(*r, event_time=0.6) for k, r in tr_runs.items()}
    for k, (log, _) in tr_runs.items():
        tr[k]["after_reaching"] = after_reaching(log, tr[k]["reached"] or 0.0)
    start = tr[ALL_NN_ROW]["reached"] or 0.0
    for c in COMPARISON:
        log, recs = run("vsc_tracking", c)
        tr_runs[c] = (log, recs)
        tr[c] = vsc_metrics(log, recs, event_time=0.6)
        tr[c]["after_reaching"] = after_reaching(log, start)
    fig_errors(tr_runs, out / "fig5_16_errors.png", "Fig. 5.16: end-effector error, tracking (load at 0.6 s)",
               event=0.6)
    fig_phase(tr_runs, 2, out / "fig5_17_phase.png", "Fig. 5.17: joint 3 phase plane, tracking",
              [("p=8, lam=15", "p=22, lam=3"), ADAPTIVE_ROWS])

    meta = load_json(bundled_path(), "NN_p weights file")["meta"]
    fig_learning(meta, out / "nn_p_learning.png")
    from nn_controllers.vsc_identifiers import bundled_path as ab_path

    id_meta = load_json(ab_path(), "NN_a/NN_b weights file")["meta"]
    fig_id_learning(id_meta, out / "nn_ab_learning.png")
    replay = identification_replay()
    fig_5_7(replay, out / "fig5_7_identification.png")
    identification = {"meta": id_meta, "replay": {j: {k: v for k, v in r.items()
                                                       if k not in ("t", "measured", "predicted", "b_nn", "b_model")}
                                                   for j, r in replay.items()}}

    dist = []
    for name, runs, windows in (("regulation + load, adaptive", load_runs["adaptive"], ((1.0, 2.0), (2.0, 4.0))),
                                ("tracking, adaptive", tr_runs["adaptive"], ((0.3, 0.6), (0.6, 2.0)))):
        for t0, t1 in windows:
            dist.append({"run": name, "window": f"[{t0:g}, {t1:g}) s", "joints": disturbance_probe(runs[1], t0, t1)})
    pmax = {}
    for name, scen, over, ev in (("regulation + load", "vsc_regulation_load", ADAPTIVE_LINE, 2.0),
                                 ("tracking", "vsc_tracking", ADAPTIVE_INTEGRAL, 0.6)):
        log, recs = run(scen, "vsc", {**over, "p_line": PROBE_P_LINE})
        m = vsc_metrics(log, recs, event_time=ev)
        m["after_reaching"] = after_reaching(log, m["reached"] or 0.0)
        pmax[name] = m

    res = {"command": COMMAND, "simple": {"settings": SIMPLE, "theorem_5_2": grid,
                                          "schedules": {str(k): v for k, v in sim.items()}},
           "chosen": chosen_k, "identification": identification, "regulation": reg, "load": load, "following": fol, "tracking": tr,
           "nn_p": {k: meta[k] for k in ("sizes", "general_epochs", "general_lr", "samples", "specialized_passes",
                                         "specialized_lr", "curves")},
           "probes": {"disturbance": dist, "p_line_max": pmax, "schedule_end": end_probe}}
    res["claims"] = [claim_fig53(sim), claim_fig55(sim), claim_theorem(grid), claim_schedule_end(end_probe),
                     claim_regulation_fastest(reg), claim_two_lines(reg), claim_share(reg), claim_chattering(reg),
                     claim_load(load), claim_following(fol), claim_order(tr), claim_tracking_best(tr)]
    res = _jsonable(res)
    (out / "metrics.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="The Chapter 5 reproduction: figures, metrics, report.")
    ap.add_argument("--out", required=True, help="folder for the figures and metrics.json")
    ap.add_argument("--report", default=None, help="write the report page (markdown) here")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"{PROG}: --out {out} exists and is not a folder", file=sys.stderr)
        return 2
    res = compute(out)
    if args.report:
        rep = Path(args.report)
        figdir = out.resolve().relative_to(rep.resolve().parent).as_posix() \
            if out.resolve().is_relative_to(rep.resolve().parent) else out.resolve().as_posix()
        rep.write_text(report(res, figdir))
    for c in res["claims"]:
        print(f"({c['id']}) {c['verdict']}: {c['numbers']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
