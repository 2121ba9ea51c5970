"""The run CSV: one row per sample k of a :class:`~arm_runtime.engine.RunLog`.

Columns are ``k, t, power, load`` and then, for each joint ``j`` in order,
``q_j, v_j, effort_j, command_j, ref_q_j, ref_v_j, ref_a_j``. Floats are
written with ``repr`` (the shortest text that parses back to the same double)
so that :func:`read_run_csv` returns the log's float64 values bit for bit; a
NaN is an empty field (the last row's command, and every sample after a run
ended early). ``power`` and ``load`` are 0/1.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

# Per-joint column prefixes and the RunLog array each one comes from.
JOINT_FIELDS = (
    ("q", "position"),
    ("v", "velocity"),
    ("effort", "effort"),
    ("command", "command"),
    ("ref_q", "ref_position"),
    ("ref_v", "ref_velocity"),
    ("ref_a", "ref_acceleration"),
)
INT_COLUMNS = ("k",)
BOOL_COLUMNS = ("power", "load")


def run_columns(joint_names) -> list[str]:
    """The CSV header for an arm with these joints."""
    return ["k", "t", "power", "load"] + [f"{prefix}_{j}" for j in joint_names for prefix, _ in JOINT_FIELDS]


def _text(x: float) -> str:
    # float.__repr__, not repr(): numpy 2 scalars repr as "np.float64(...)".
    return "" if x != x else float.__repr__(x)


def write_run_csv(log, path) -> Path:
    """Write ``log`` (a RunLog) to ``path`` in the format above; returns the path."""
    path = Path(path)
    n = len(log.joint_names)
    per_joint = [getattr(log, attr) for _, attr in JOINT_FIELDS]
    with path.open("w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(run_columns(log.joint_names))
        for k in range(len(log.t)):
            row = [str(k), _text(float(log.t[k])), str(int(log.power[k])), str(int(log.load[k]))]
            for i in range(n):
                row += [_text(float(a[k, i])) for a in per_joint]
            out.writerow(row)
    return path


def read_run_csv(path) -> dict[str, np.ndarray]:
    """Column name -> array of a run CSV: ``k`` int64, ``power``/``load`` bool, the rest float64."""
    path = Path(path)
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty file, expected a run CSV header")
    header, body = rows[0], rows[1:]
    for line, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}:{line}: {len(row)} fields, the header has {len(header)}")
    columns = list(zip(*body)) if body else [()] * len(header)
    out = {}
    for name, values in zip(header, columns):
        if name in INT_COLUMNS:
            out[name] = np.array([int(v) for v in values], dtype=np.int64)
        elif name in BOOL_COLUMNS:
            out[name] = np.array([v == "1" for v in values], dtype=bool)
        else:
            out[name] = np.array([float(v) if v else np.nan for v in values], dtype=np.float64)
    return out
