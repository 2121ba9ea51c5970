"""The figures of the Chapter 3 comparison (Figs. 3.5-3.10 analogues): per motion the end-effector error of every
controller, a magnified panel and the per-joint errors (:func:`arm_graph.plotting.plot_error_panels`)."""
from __future__ import annotations

from pathlib import Path

from arm_graph.plotting import plot_error_panels

from .probes import zoom_interval
from .readings import LEDGER

LABELS = {"computed_torque": "computed torque (10 % H error)", "pid": "PID",
          "mrac1": "control 1 (model 1)", "mrac2": "control 2 (model 2)", "mrac3": "control 3 (model 3)"}
COLORS = {"computed_torque": "black", "pid": "tab:gray", "mrac1": "tab:blue", "mrac2": "tab:orange",
          "mrac3": "tab:green"}


def title(name: str, ledger=LEDGER) -> str:
    fig = ledger.value("figures").get(name)
    return f"{name}: end-effector and joint errors" + (f" (Fig. {fig} analogue)" if fig else "")


def plot_motion(scenario, logs: dict, folder: Path, ledger=LEDGER) -> Path:
    """``<scenario>.png``: the errors of the runs ``logs`` ({controller: log}) of one motion."""
    t0, t1, what = zoom_interval(scenario, ledger)
    path = folder / f"{scenario.name}.png"
    plot_error_panels({LABELS.get(c, c): g for c, g in logs.items()}, path, title=title(scenario.name, ledger),
                      band=ledger.value("band"), zoom=(t0, t1), zoom_label=f"magnified: {what}",
                      colors={LABELS.get(c, c): COLORS.get(c) for c in logs})
    return path
