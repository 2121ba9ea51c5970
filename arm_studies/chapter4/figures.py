"""The figures of the Chapter 4 page (analogues of Figs. 4.3-4.16), one PNG per example and case."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from arm_studies.common.figures import save_figure

from .readings import LEDGER, MSE_DEFINITIONS


def _save(fig, path: Path) -> None:
    save_figure(fig, path, dpi=90)


def _fig(rows=1, cols=1, size=(8, 4.5)):
    from matplotlib.figure import Figure
    fig = Figure(figsize=size)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _ex41(result: dict, out: Path, target: float) -> list[str]:
    names = []
    for r in result["example_41"]:
        fig, ax = _fig(1, 2, (10, 4))
        for j, d in enumerate(MSE_DEFINITIONS):
            a = ax[0][j]
            a.semilogy(r["dynamic"][d], label="dynamic (2 nodes, LMS)", color="tab:blue")
            a.semilogy(r["static"][d], label="static MLP (2 hidden, backprop)", color="tab:red")
            a.axhline(target, color="gray", ls=":", lw=1)
            a.set_xlabel("pass")
            a.set_ylabel(f"MSE ({d})")
            a.grid(True, which="both", alpha=0.3)
        ax[0][0].legend(fontsize=8)
        fig.suptitle(f"Example 4.1, input gain {r['gain']:g}: learning curves (Fig. 4.3 analogue)")
        name = f"ex41_gain{r['gain']:g}.png"
        _save(fig, out / name)
        names.append(name)
    return names


def _ex42(result: dict, out: Path) -> list[str]:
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
    return ["ex42.png"]


def _ex43(result: dict, out: Path) -> list[str]:
    names = []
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
    return names


def _ex44(result: dict, out: Path, threshold: float) -> list[str]:
    r = result["example_44"]
    fig, ax = _fig(1, 2, (10, 4))
    for kind, color in (("dynamic", "tab:blue"), ("static", "tab:red")):
        ax[0][0].semilogy(np.arange(1, len(r[kind]["changes"]) + 1), np.maximum(r[kind]["changes"], 1e-300),
                          color=color, label=kind)
        ax[0][1].semilogy(np.maximum(r[kind]["mse"], 1e-300), color=color, label=kind)
    ax[0][0].axhline(threshold, color="gray", ls=":", lw=1)
    ax[0][0].set_ylabel("relative weight change per pass")
    ax[0][1].set_ylabel("MSE (frozen)")
    for a in ax[0]:
        a.set_xlabel("pass")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Example 4.4 (Chen 1990): weight settling and learning curves")
    _save(fig, out / "ex44.png")
    return ["ex44.png"]


def _ex45(result: dict, out: Path) -> list[str]:
    names = []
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


def write_figures(result: dict, out: Path, ledger=LEDGER) -> list[str]:
    """Every figure of the page into ``out``; their names, in the page's order."""
    return (_ex41(result, out, ledger.value("mse_target_41")) + _ex42(result, out) + _ex43(result, out)
            + _ex44(result, out, ledger.value("settle_threshold")) + _ex45(result, out))
