"""The mapping study's figures: training MSE per epoch (median over the initialisations, band min..max)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arm_studies.common.figures import save_figure

from .claims import LABEL

COLORS = {("rls", "3-layer"): "tab:blue", ("rls", "4-layer"): "tab:green",
          ("backprop", "3-layer"): "tab:orange", ("backprop", "4-layer"): "tab:red"}


def plot_task(path: Path, entry: dict, nets: dict, epochs: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    e = np.arange(epochs + 1)
    for key, run_ in entry["runs"].items():
        a, n = key.split("/")
        color = COLORS[(a, n)]
        style = "-" if a == "rls" else "--"
        setting = ", ".join(f"{k}={v:g}" for k, v in run_["setting"].items())
        ax.fill_between(e, run_["min_curve"], run_["max_curve"], color=color, alpha=0.12, linewidth=0)
        ax.semilogy(e, run_["median_curve"], style, color=color, lw=1.6,
                    label=f"{LABEL[a]}, {n} {tuple(nets[n])} ({setting})")
    for k, v in entry["threshold_mse"].items():
        ax.axhline(v, color="gray", lw=0.8, ls=":")
        ax.text(epochs, v, f" {k}", fontsize=7, color="gray", va="bottom", ha="right")
    ax.set_xlabel("epoch")
    ax.set_ylabel("training MSE")
    ax.set_title(f"{entry['formula']}  [stands for {entry['stands_for']}]", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path, dpi=100, palette=False)
    plt.close(fig)
