"""Tracking metrics of a run: joint and end-effector errors, learning time, saturations."""
from __future__ import annotations

import numpy as np

from stanford_arm_sim.kinematics import forward_position


def tracking_metrics(t, position, ref_position, saturations=None, band=None) -> dict:
    """RMS and maximum of the position error e = y_d - y per joint and of the
    end-effector position error |p(y_d) - p(y)|, over the samples that exist.

    ``band`` (m): the learning time is the first instant after which the
    end-effector error stays below it (None if it never settles).
    """
    ok = np.all(np.isfinite(position), axis=1)
    e = ref_position[ok] - position[ok]
    ee = np.linalg.norm(forward_position(ref_position[ok]) - forward_position(position[ok]), axis=1)
    out = {
        "samples": int(ok.sum()),
        "rms_joint_error": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "max_joint_error": np.max(np.abs(e), axis=0).tolist(),
        "rms_ee_error": float(np.sqrt(np.mean(ee**2))),
        "max_ee_error": float(np.max(ee)),
    }
    if band is not None:
        above = np.nonzero(ee > band)[0]
        tt = np.asarray(t)[ok]
        out["learning_band"] = band
        out["learning_time"] = (float(tt[above[-1] + 1]) if len(above) and above[-1] + 1 < len(tt)
                                else (0.0 if not len(above) else None))
    if saturations is not None:
        out["saturations"] = [int(s) for s in saturations]
    return out


def ee_error(position, ref_position) -> np.ndarray:
    return np.linalg.norm(forward_position(ref_position) - forward_position(position), axis=1)
