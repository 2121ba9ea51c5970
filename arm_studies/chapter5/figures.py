"""The figures of the Chapter 5 page (Figs. 5.3-5.5, 5.7, 5.10-5.17, the learning curves)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from arm_studies.common.figures import save_figure
from nn_controllers import sliding
from stanford_arm_sim.metrics import ee_error

from .readings import ALL_NN_ROW, LEDGER, NN_P_ROW
from .runs import JOINTS, simple

COLORS = {"p=5, c=1": "tab:blue", "p=5, c=5": "tab:orange", "p=1, c=1": "tab:green", "p=1, c=5": "tab:red",
          "adaptive": "black", NN_P_ROW: "tab:purple", ALL_NN_ROW: "tab:brown", "c=2.2, p=5": "tab:blue",
          "p=8, lam=15": "tab:blue", "p=22, lam=3": "tab:orange", "mrac1": "tab:olive",
          "computed_torque": "tab:gray"}


def _finish(fig, path):
    fig.tight_layout()
    save_figure(fig, path)


def fig_5_3(sim, path, ledger=LEDGER):
    fig = Figure(figsize=(7, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for rho in ledger.value("rho_53"):
        ax.plot([r["k"] for r in sim[rho]], [r["total"] for r in sim[rho]], label=f"rho0 = {rho:g}")
    ax.set(xlabel="k (number of sliding lines)", ylabel="total time T = k dT + (k-1) dt (s)", yscale="log",
           title="Fig. 5.3: total time against k (dt = 0.1 s, p_max = 20, c1 = 0.6)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    _finish(fig, path)


def fig_5_4(path, ledger=LEDGER):
    S = simple(ledger)
    fig = Figure(figsize=(10, 8))
    for i, k in enumerate(ledger.value("k_54")):
        ax = fig.add_subplot(2, 2, i + 1)
        for rho in ledger.value("rho_54"):
            sch = sliding.line_schedule(k, rho, S["c1"], S["dt"], S["p_max"], S["epsilon"], S["c_max"])
            _, x1, x2, _ = sliding.simulate_schedule(sch, S["p_max"], 1e-9, S["c_max"])
            ax.plot(x1 / rho, x2 / rho, lw=1, label=f"rho0 = {rho:g}")
        ax.set(title=f"k = {k}", xlabel="x1 / rho0", ylabel="x2 / rho0")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 5.4: phase-plane trajectories with the slope stepped up (scaled by rho0)")
    _finish(fig, path)


def fig_5_5(sim, path, ledger=LEDGER):
    dt, k_max = ledger.value("push_time"), ledger.value("k_max")
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    ks = np.arange(1, k_max + 1)
    for rho in ledger.value("rho_55"):
        ax.plot(ks, [r["dT"] for r in sim[rho]], lw=1, label=f"rho0 = {rho:g}")
    for e in ledger.value("shares"):
        ax.plot(ks[1:], [sliding.share_dT(int(k), e, dt) for k in ks[1:]], "k--", lw=0.7)
        ax.annotate(f"e = {e:g}", (ks[-1], sliding.share_dT(k_max, e, dt)), fontsize=7)
    ax.set(xlabel="k", ylabel="dT (s)", yscale="log", title="Fig. 5.5: dT against k; dashed: share e reached")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _finish(fig, path)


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
    _finish(fig, path)


def fig_errors(runs, path, title, event=None, ledger=LEDGER):
    fig = Figure(figsize=(9, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for name, (log, _) in runs.items():
        ax.plot(log.t, np.maximum(ee_error(log.position, log.ref_position), 1e-7), lw=0.9,
                color=COLORS.get(name), label=name)
    if event is not None:
        ax.axvline(event, color="tab:purple", lw=0.8, ls=":")
    ax.axhline(ledger.value("order_of"), color="k", lw=0.5, ls="--")
    ax.set(xlabel="t (s)", ylabel="end-effector error (m)", yscale="log", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    _finish(fig, path)


def fig_velocity(log, path, title):
    fig = Figure(figsize=(8, 3.5))
    ax = fig.add_subplot(1, 1, 1)
    for i, j in enumerate(JOINTS):
        ax.plot(log.t, log.ref_velocity[:, i] - log.velocity[:, i], lw=0.8, label=j)
    ax.set(xlabel="t (s)", ylabel="velocity error e_i,2", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    _finish(fig, path)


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
    _finish(fig, path)


def fig_id_learning(meta, path):
    fig = Figure(figsize=(6, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    for j, c in sorted(meta["mse_per_pass"].items()):
        ax.plot(range(len(c)), c, marker=".", lw=0.8, label=j)
    ax.set(title="NN_a, NN_b: prediction MSE of y'' per pass", xlabel="pass", yscale="log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    _finish(fig, path)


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
    _finish(fig, path)
