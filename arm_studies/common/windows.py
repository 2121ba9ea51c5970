"""Guards before a "not confirmed": one common window for a comparison, and upper-bound rows.

* Two controllers compared over windows of their own (each from its own reaching time, say)
  can make one side unable to pass: :func:`common_window` gives the one window every row uses.
* A learned component that fails may fail for its training, not its method:
  :func:`upper_bound_rows` puts beside each learned row its upper bounds (the oracle, the ideal
  function the network is meant to learn; or the network trained until its training error stops
  falling), and :func:`diagnosis` says which of the two the rows show.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .tables import markdown_table

ORACLE, CONVERGED = "oracle", "trained to convergence"


def common_window(windows: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    """The one window inside every row's own ``(start, end)``: the latest start to the earliest end."""
    if not windows:
        raise ValueError("common_window needs at least one window")
    start = max(s for s, _ in windows.values())
    end = min(e for _, e in windows.values())
    if not start < end:
        late = max(windows, key=lambda k: windows[k][0])
        early = min(windows, key=lambda k: windows[k][1])
        raise ValueError(f"no common window: {late!r} starts at {start:g}, after {early!r} ends at {end:g}")
    return float(start), float(end)


def in_window(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """The samples of times ``t`` inside ``window`` (start included, end included)."""
    t = np.asarray(t, dtype=float)
    return (t >= window[0]) & (t <= window[1])


def rms_in(t, values, window: tuple[float, float]) -> float:
    """RMS of ``values`` over the samples of ``t`` inside ``window`` (NaN when none is)."""
    v = np.asarray(values, dtype=float)[in_window(t, window)]
    return float(np.sqrt(np.mean(v ** 2))) if v.size else float("nan")


def window_note(window: tuple[float, float], windows: Mapping[str, tuple[float, float]], unit: str = "s") -> str:
    """One sentence for the page: the common window and where it comes from."""
    own = ", ".join(f"{k} [{s:g}, {e:g}]" for k, (s, e) in windows.items())
    return (f"One window for every row: [{window[0]:g}, {window[1]:g}] {unit}, the overlap of the rows' own "
            f"windows ({own}).")


@dataclass(frozen=True)
class UpperBound:
    """What a learned component would reach at best: ``kind`` is :data:`ORACLE` or :data:`CONVERGED`."""

    kind: str
    values: Mapping[str, float]
    note: str = ""

    def __post_init__(self):
        if self.kind not in (ORACLE, CONVERGED):
            raise ValueError(f"an upper bound is {ORACLE!r} or {CONVERGED!r}, not {self.kind!r}")


def upper_bound_rows(columns: Sequence[str], learned: Mapping[str, Mapping[str, float]],
                     bounds: Mapping[str, Sequence[UpperBound]], fmt: Callable[[float], str] = "{:.3g}".format
                     ) -> list[list[str]]:
    """Rows ``[label, kind, *values]``: each learned row (kind ``learned``), then its upper bounds.

    A learned row with no upper bound is refused: the page would show a failure it cannot explain."""
    missing = [label for label in learned if not bounds.get(label)]
    if missing:
        raise ValueError(f"no upper bound for {', '.join(missing)}: give an oracle or a converged training")
    rows = []
    for label, values in learned.items():
        rows.append([label, "learned"] + [_cell(values, c, fmt) for c in columns])
        for b in bounds[label]:
            kind = b.kind + (f" ({b.note})" if b.note else "")
            rows.append([f"{label}, upper bound", kind] + [_cell(b.values, c, fmt) for c in columns])
    return rows


def upper_bound_table(columns: Sequence[str], learned, bounds, fmt=None) -> str:
    rows = upper_bound_rows(columns, learned, bounds, **({} if fmt is None else {"fmt": fmt}))
    return markdown_table(["run", "kind", *columns], rows)


def diagnosis(learned_passes: bool, bound_passes: bool) -> str:
    """What a learned row and its upper bound say together about a failure."""
    if learned_passes:
        return "the learned component passes"
    if bound_passes:
        return "the training falls short: its upper bound passes"
    return "the method fails: even its upper bound does not pass"


def _cell(values: Mapping[str, float], column: str, fmt) -> str:
    v = values.get(column)
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else fmt(v)
