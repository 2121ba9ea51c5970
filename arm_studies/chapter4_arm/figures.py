"""Fig. 4.19's content: desired and actual joint positions under dnn on the mismatched start."""
from __future__ import annotations

from arm_studies.common.figures import save_figure


def plot_joints(log, path, joints, after: float) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), layout="constrained")
    units = ("rad", "rad", "m")
    for i, joint in enumerate(joints):
        ax = fig.add_subplot(3, 1, i + 1)
        ax.plot(log.t, log.ref_position[:, i], "k--", lw=1.0, label="desired")
        ax.plot(log.t, log.position[:, i], lw=1.2, label="dnn")
        ax.axvline(after, color="gray", lw=0.8, ls=":")
        ax.set_ylabel(f"{joint} ({units[i]})")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(loc="upper right")
    ax.set_xlabel("t (s)")
    fig.suptitle("dnn on dnn_mismatch: desired and actual joint positions (cf. Fig. 4.19)")
    save_figure(fig, path)
