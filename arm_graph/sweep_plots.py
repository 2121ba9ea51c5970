"""Summary plots of a sweep's table (:mod:`.sweep`): PNGs on matplotlib's Agg canvas.

* ``<metric>_vs_<axis>.png`` for each numeric axis: every finished run (dots)
  and the mean at each axis value (line), the other axes pooled;
* ``<metric>_heatmap.png``: the mean over the first two numeric axes (the
  others pooled), when there are two;
* ``<metric>_repeats.png``: with ``repeats`` > 1 or a ``plant.noise_seed``
  axis, a box plot per value of the first other axis of the spread over the
  seeds (and the remaining axes). Seed axes are never an x axis.

Runs that did not finish are left out and counted in the titles.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .sweep_spec import SEED_AXES


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=100)
    return path


def _finished(rows, metric):
    out = []
    for row in rows:
        v = row.get(metric)
        if row["status"] == "finished" and isinstance(v, (int, float)) and math.isfinite(v):
            out.append(row)
    return out


def _note(rows, used) -> str:
    left = len(rows) - len(used)
    return f" ({left} runs not finished, left out)" if left else ""


def plot_sweep(sweep, rows: list[dict], folder: Path, metric: str) -> list[Path]:
    """Draw the plots above into ``folder`` (created); returns the files."""
    used = _finished(rows, metric)
    if not used:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    axes = sweep.numeric_axes
    written = []
    for axis in axes:
        xs = np.array([r[axis] for r in used], dtype=float)
        ys = np.array([r[metric] for r in used], dtype=float)
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot()
        ax.plot(xs, ys, ".", alpha=0.4, color="tab:blue", label="runs")
        grid = np.unique(xs)
        ax.plot(grid, [ys[xs == g].mean() for g in grid], "-o", color="black", label="mean")
        ax.set_xlabel(axis)
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title(f"{sweep.name}: {metric} vs {axis}{_note(rows, used)}", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, folder / f"{_safe(metric)}_vs_{_safe(axis)}.png"))
    if len(axes) >= 2:
        a, b = axes[:2]
        xa, xb = sorted({r[a] for r in used}), sorted({r[b] for r in used})
        grid = np.full((len(xb), len(xa)), np.nan)
        for j, vb in enumerate(xb):
            for i, va in enumerate(xa):
                vals = [r[metric] for r in used if r[a] == va and r[b] == vb]
                if vals:
                    grid[j, i] = np.mean(vals)
        fig = Figure(figsize=(6, 4.5))
        ax = fig.add_subplot()
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xa)), [f"{v:.3g}" for v in xa], rotation=45, fontsize=7)
        ax.set_yticks(range(len(xb)), [f"{v:.3g}" for v in xb], fontsize=7)
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        fig.colorbar(im, ax=ax, label=f"mean {metric}")
        ax.set_title(f"{sweep.name}: mean {metric}{_note(rows, used)}", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, folder / f"{_safe(metric)}_heatmap.png"))
    seeded = sweep.repeats > 1 or any(a in SEED_AXES for a in sweep.axes)
    if seeded:
        others = [a for a in sweep.axes if a not in SEED_AXES]
        first = others[0] if others else None
        groups = sorted({r[first] for r in used}, key=str) if first else [None]
        data = [[r[metric] for r in used if first is None or r[first] == g] for g in groups]
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot()
        ax.boxplot(data)
        ax.set_xticks(range(1, len(groups) + 1), ["all" if g is None else str(g) for g in groups],
                      rotation=45, fontsize=7)
        ax.set_xlabel(first or "")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        over = f"{sweep.repeats} repeats" if sweep.repeats > 1 else "noise seeds"
        ax.set_title(f"{sweep.name}: {metric} over {over}{_note(rows, used)}", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, folder / f"{_safe(metric)}_repeats.png"))
    return written
