"""PNG plots of runs: one run in detail, and the end-effector error of several controllers.

Figures are drawn on matplotlib's Agg canvas directly (no pyplot), so plotting
works headless and never touches the global backend of a host program.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from stanford_arm_sim.dh import STANFORD_DH

from stanford_arm_sim.metrics import ee_error

_KIND = {link.name: link.kind for link in STANFORD_DH}


def _units(joint: str) -> tuple[str, str]:
    """(position unit, effort unit) of a joint."""
    return ("m", "N") if _KIND.get(joint) == "prismatic" else ("rad", "N m")


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """[first, last] sample indices of each run of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1))


def _mark_events(ax, log) -> None:
    """Shade power-failure samples (actuation is zero until the next sample) and
    draw a line at each grasp (solid) and release (dotted)."""
    power = np.asarray(log.power, dtype=bool)
    for first, last in _spans(~power):
        ax.axvspan(log.t[first], log.t[last] + log.period, color="tab:red", alpha=0.15, lw=0,
                   label="power failure")
    load = np.asarray(log.load, dtype=int)
    change = np.nonzero(np.diff(load))[0] + 1
    if load[0]:
        change = np.concatenate(([0], change))
    for k in change:
        grasp = bool(load[k])
        ax.axvline(log.t[k], color="tab:purple", lw=1.0, ls="-" if grasp else ":",
                   label="grasp" if grasp else "release")


def _save(fig: Figure, path) -> Path:
    path = Path(path)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=100)
    return path


def _finish(fig, ax, title: str, path) -> Path:
    """One legend entry per label (events are marked on every axis), the title, the file."""
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_run(log, path, title: str = "", band: float | None = None) -> Path:
    """One run: reference vs measured position, position error and applied effort
    of each joint (one column per joint), and the end-effector error below;
    power failures and grasps from the log's power/load columns are marked. A
    supervised run (``log.decisions``) gets one more row: the variant in force
    per joint, each switch labelled with what decided it (the rule that fired)."""
    n = len(log.joint_names)
    supervised = bool(getattr(log, "decisions", None)) and np.size(log.variant) > 0
    rows = 5 if supervised else 4
    # A fixed layout: constrained layout would double the drawing time of this figure.
    fig = Figure(figsize=(4.2 * n, 11 + 2.4 * (rows - 4)))
    grid = fig.add_gridspec(rows, n, left=0.07, right=0.985, bottom=0.05, top=0.925, hspace=0.32, wspace=0.3)
    t = log.t
    for i, joint in enumerate(log.joint_names):
        pos_unit, effort_unit = _units(joint)
        ax = fig.add_subplot(grid[0, i])
        ax.plot(t, log.ref_position[:, i], "k--", lw=1.0, label="reference")
        ax.plot(t, log.position[:, i], "tab:blue", lw=1.2, label="measured")
        ax.set_title(joint)
        ax.set_ylabel(f"position ({pos_unit})")
        ax.legend(loc="best", fontsize="small")
        ax = fig.add_subplot(grid[1, i])
        ax.plot(t, log.ref_position[:, i] - log.position[:, i], "tab:orange", lw=1.2)
        ax.set_ylabel(f"error $y_d - y$ ({pos_unit})")
        ax = fig.add_subplot(grid[2, i])
        # effort[k] was applied over the interval that ended at sample k.
        ax.plot(t, log.effort[:, i], "tab:green", lw=1.2, drawstyle="steps-pre")
        ax.set_ylabel(f"applied effort ({effort_unit})")
        ax.set_xlabel("t (s)")
        if supervised:
            _plot_variants(fig.add_subplot(grid[4, i]), log, i)
    ax = fig.add_subplot(grid[3, :])
    ax.plot(t, 1e3 * ee_error(log.position, log.ref_position), "tab:red", lw=1.2,
            label="end-effector error")
    if band is not None:
        ax.axhline(1e3 * band, color="gray", ls="--", lw=1.0, label=f"learning band {1e3 * band:g} mm")
    ax.set_ylabel("|p(y_d) - p(y)| (mm)")
    ax.set_xlabel("t (s)")
    for a in fig.axes:
        _mark_events(a, log)
        a.grid(True, alpha=0.3)
    return _finish(fig, ax, title, path)


def _plot_variants(ax, log, i: int) -> None:
    """The variant in force at each sample of joint ``i``; a decision of sample k that
    switched the variant (in force from k+1) is labelled with its source."""
    joint = log.joint_names[i]
    v = np.asarray(log.variant)[:, i]
    ax.plot(log.t, v, "tab:purple", lw=1.4, drawstyle="steps-post")
    sources = {d[3] for d in log.decisions}
    # One source (the classifier) says nothing per switch: it goes in the title instead.
    for k, j, variant, source, _ in log.decisions if len(sources) > 1 else ():
        if j == joint and k + 1 < len(v) and v[k] != v[k + 1] and v[k + 1] == variant:
            ax.annotate(source, (log.t[k + 1], variant), xytext=(2, 4), textcoords="offset points",
                        fontsize="x-small", rotation=60, color="tab:purple")
    if len(sources) == 1:
        ax.set_title(f"variants decided by: {next(iter(sources))}", fontsize="small")
    ax.set_ylim(0.5, 3.9)
    ax.set_yticks([1, 2, 3])
    ax.set_ylabel("MRAC variant in force")
    ax.set_xlabel("t (s)")


def plot_comparison(logs: dict, path, title: str = "", band: float | None = None) -> Path:
    """End-effector error (log scale) of several runs of one scenario; ``logs``
    maps a label (the controller) to its RunLog."""
    fig = Figure(figsize=(10, 5), layout="constrained")
    ax = fig.add_subplot()
    for label, log in logs.items():
        ax.plot(log.t, 1e3 * ee_error(log.position, log.ref_position), lw=1.2,
                label=f"{label} ({log.status})" if log.status != "finished" else label)
    if band is not None:
        ax.axhline(1e3 * band, color="gray", ls="--", lw=1.0, label=f"learning band {1e3 * band:g} mm")
    if logs:
        # Events are the scenario's, the same in every run: mark them once, from
        # the run that lasted longest (a run that ended early logs no later events).
        _mark_events(ax, max(logs.values(), key=lambda g: int(np.isfinite(g.position).all(axis=1).sum())))
    # Zero error (e.g. at t = 0 without a start mismatch) has no place on a log axis.
    ax.set_yscale("log", nonpositive="mask")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("end-effector error (mm)")
    ax.grid(True, which="both", alpha=0.3)
    return _finish(fig, ax, title, path)


def plot_error_panels(logs: dict, path, title: str = "", band: float | None = None,
                      zoom: tuple[float, float] | None = None, zoom_label: str = "",
                      colors: dict | None = None) -> Path:
    """End-effector error of several runs of one scenario (log scale), a
    magnified panel over ``zoom`` = (t0, t1) seconds (shaded on the full view),
    and one panel of |y_d - y| per joint. ``logs`` maps a label to its RunLog;
    ``colors`` optionally maps a label to a matplotlib colour."""
    colors = colors or {}
    logs = dict(logs)
    joints = next(iter(logs.values())).joint_names if logs else ()
    n = max(len(joints), 1)
    # A fixed layout (constrained layout triples the drawing time of this figure).
    fig = Figure(figsize=(10, 9))
    grid = fig.add_gridspec(3, n, height_ratios=(1.15, 1.0, 0.9), left=0.075, right=0.985, bottom=0.055,
                            top=0.875, hspace=0.38, wspace=0.28)
    full = fig.add_subplot(grid[0, :])
    magnified = fig.add_subplot(grid[1, :]) if zoom is not None else None
    # The longest run carries every event of the scenario (see plot_comparison).
    longest = (max(logs.values(), key=lambda g: int(np.isfinite(g.position).all(axis=1).sum()))
               if logs else None)
    for ax in (full, magnified):
        if ax is None:
            continue
        for label, log in logs.items():
            shown = label if log.status == "finished" else f"{label} ({log.status})"
            ax.plot(log.t, 1e3 * ee_error(log.position, log.ref_position), lw=1.2, label=shown,
                    color=colors.get(label))
        if band is not None:
            ax.axhline(1e3 * band, color="gray", ls="--", lw=1.0, label=f"learning band {1e3 * band:g} mm")
        if longest is not None:
            _mark_events(ax, longest)
        ax.set_yscale("log", nonpositive="mask")
        ax.set_ylabel("end-effector error (mm)")
        ax.grid(True, which="both", alpha=0.3)
    full.set_xlabel("t (s)")
    if magnified is not None:
        t0, t1 = zoom
        full.axvspan(t0, t1, color="gold", alpha=0.18, lw=0, label="magnified below")
        magnified.set_xlim(t0, t1)
        # Scale the magnified panel to the data inside the interval.
        inside = [1e3 * ee_error(g.position, g.ref_position)[(g.t >= t0) & (g.t <= t1)] for g in logs.values()]
        values = np.concatenate(inside) if inside else np.zeros(0)
        values = values[np.isfinite(values) & (values > 0)]
        if values.size:
            magnified.set_ylim(values.min() / 1.5, values.max() * 1.5)
        magnified.set_xlabel("t (s)")
        magnified.set_title(zoom_label or f"magnified: {t0:g}-{t1:g} s", fontsize="medium")
    handles, labels = full.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    # Above the axes, so that no curve hides behind it.
    fig.legend(unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=4,
               fontsize="small", frameon=False)
    for i, joint in enumerate(joints):
        pos_unit, _ = _units(joint)
        ax = fig.add_subplot(grid[2, i])
        for label, log in logs.items():
            ax.plot(log.t, np.abs(log.ref_position[:, i] - log.position[:, i]), lw=1.0, color=colors.get(label))
        if longest is not None:
            _mark_events(ax, longest)
        ax.set_yscale("log", nonpositive="mask")
        ax.set_title(f"{joint}: |y_d - y| ({pos_unit})", fontsize="medium")
        ax.set_xlabel("t (s)")
        ax.grid(True, which="both", alpha=0.3)
    if title:
        fig.suptitle(title, y=0.99)
    return _save_compact(fig, path)


def _save_compact(fig: Figure, path) -> Path:
    """Save as a 256-colour palette PNG (a third of the size of the RGBA one;
    line plots lose nothing visible). Pillow comes with matplotlib."""
    path = Path(path)
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png")
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path
