"""The composite task's figures: the reference (Fig. 3.19 analogue), the end-effector error of every run
(Figs. 3.20-3.21 analogue) and the control in force per joint."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from arm_studies.common.figures import save_figure
from stanford_arm_sim.metrics import ee_error

from .claims import SWITCHED
from .readings import LEDGER
from .runs import JOINTS, schedule_variant, switch_times

COLORS = {"control 1 only": "tab:blue", "control 2 only": "tab:orange", "rule-switched": "tab:green",
          "classifier-switched": "tab:red", "dissertation's schedule": "tab:gray"}


def _events(ax, log, label=True) -> None:
    power = np.asarray(log.power, dtype=bool)
    off = np.nonzero(~power)[0]
    if off.size:
        ax.axvspan(log.t[off[0]], log.t[off[-1]] + log.period, color="tab:red", alpha=0.15, lw=0,
                   label="power failure" if label else None)
    grasp = np.nonzero(np.diff(np.asarray(log.load, dtype=int)) > 0)[0] + 1
    for k in grasp:
        ax.axvline(log.t[k], color="tab:purple", lw=1.0, label="grasp" if label else None)


def plot_reference(log, path, ledger=LEDGER) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5))
    grid = fig.add_gridspec(3, 1, left=0.09, right=0.98, bottom=0.07, top=0.9, hspace=0.35)
    units = ("rad", "rad", "m")
    for i, j in enumerate(JOINTS):
        ax = fig.add_subplot(grid[i, 0])
        ax.plot(log.t, log.ref_position[:, i], "k", lw=1.2, label="desired $y_d$")
        ax.plot(log.t, log.position[:, i], color="tab:red", lw=0.9, ls="--", label="measured (classifier-switched)")
        _events(ax, log, label=i == 0)
        for t0, _ in ledger.value("schedule")[1:]:
            ax.axvline(t0, color="gray", lw=0.8, ls=":")
        ax.set_ylabel(f"{j} ({units[i]})")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(loc="upper left", fontsize="small", ncol=4)
    ax.set_xlabel("t (s)")
    fig.suptitle("composite task: reference trajectories (Fig. 3.19 analogue); dotted: 0.4, 2.58, 3.0 s")
    return save_figure(fig, path)


def plot_error(logs: dict, path, ledger=LEDGER) -> Path:
    from matplotlib.figure import Figure
    from matplotlib.transforms import blended_transform_factory

    fig = Figure(figsize=(10, 8))
    grid = fig.add_gridspec(2, 1, left=0.08, right=0.98, bottom=0.07, top=0.86, hspace=0.38)
    full, mag = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0])
    longest = logs["control 1 only"]
    for ax in (full, mag):
        for label, log in logs.items():
            ax.plot(log.t, 1e3 * ee_error(log.position, log.ref_position), lw=1.1 if label in SWITCHED else 0.9,
                    color=COLORS[label], label=label, ls=":" if label == "dissertation's schedule" else "-")
        _events(ax, longest, label=ax is full)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylabel("end-effector error (mm)")
    full.set_yscale("log", nonpositive="mask")
    band, (t0, t1), peak = ledger.values("band", "zoom", "peak_window")
    full.axhline(1e3 * band, color="gray", ls="--", lw=0.8, label=f"{1e3 * band:g} mm band")
    full.set_title("whole run (log scale)", fontsize="medium")
    mag.set_xlim(t0, t1)
    # Scaled to the error outside the power-failure transient (its ~10 mm peak would flatten the rest).
    off = np.nonzero(~np.asarray(longest.power, dtype=bool))[0]
    fail = (longest.t[off[0]], longest.t[off[-1]] + peak) if off.size else (math.inf, math.inf)
    inside = np.concatenate([1e3 * ee_error(g.position, g.ref_position)[(g.t >= t0) & (g.t <= t1)
                                                                         & ~((g.t >= fail[0]) & (g.t <= fail[1]))]
                             for g in logs.values()])
    mag.set_ylim(0, 1.25 * float(np.nanmax(inside)))
    mag.set_title(f"magnified, {t0:g}-{t1:g} s, linear (the power-failure peak is off scale)\nticks: switching "
                  "instants (any joint) of the rule-switched (lower row) and classifier-switched (upper row) runs",
                  fontsize="medium")
    tr = blended_transform_factory(mag.transData, mag.transAxes)
    for row, label in enumerate(SWITCHED):
        times = sorted({t for sw in switch_times(logs[label]).values() for t, _ in sw})
        mag.plot(times, [0.91 + 0.05 * row] * len(times), "|", color=COLORS[label], ms=9, mew=1.3, transform=tr)
    mag.set_xlabel("t (s)")
    handles, labels = full.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    fig.legend(unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=4,
               fontsize="small", frameon=False)
    fig.suptitle("composite task: end-effector position error (Figs. 3.20-3.21 analogue)", y=0.99)
    return save_figure(fig, path)


def plot_switching(logs: dict, path, ledger=LEDGER) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5))
    grid = fig.add_gridspec(3, 1, left=0.09, right=0.98, bottom=0.08, top=0.87, hspace=0.4)
    ref = logs["rule-switched"]
    t = ref.t[:-1]
    for i, j in enumerate(JOINTS):
        ax = fig.add_subplot(grid[i, 0])
        ax.step(t, schedule_variant(t, ledger) + 0.0, where="post", color="lightgray", lw=4,
                label="dissertation's timeline (all joints)")
        ax.step(t, ref.variant[:-1, i] - 0.04, where="post", color=COLORS["rule-switched"], lw=1.2,
                label="rule base")
        c = logs["classifier-switched"]
        ax.step(t, c.variant[:-1, i] + 0.04, where="post", color=COLORS["classifier-switched"], lw=1.2,
                label="classifier")
        _events(ax, ref, label=i == 0)
        ax.set_yticks([1, 2], ["control 1", "control 2"])
        ax.set_ylim(0.7, 2.3)
        ax.set_title(j, fontsize="medium")
        ax.grid(True, axis="x", alpha=0.3)
    ax.set_xlabel("t (s)")
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=5, fontsize="small",
               frameon=False)
    fig.suptitle("composite task: control in force per joint (rule-switched and classifier-switched runs)", y=0.99)
    return save_figure(fig, path)
