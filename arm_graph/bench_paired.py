"""Two sides of a comparison timed by turns, in one window.

A ratio of a loop to its floor (or of the plant to MuJoCo) is only as good as the
moment each side was timed in: on a shared host the speed moves within minutes,
so two sides timed one after the other can differ by the host's drift alone.
:func:`alternate` times a pass of each side by turns, in ABBA order so neither
always runs first, and the ratio is the median of each pair's own ratio.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


def timed(body):
    """``body`` as a side for :func:`alternate`: one pass, timed whole, returning (wall, CPU) seconds."""
    def side() -> tuple[float, float]:
        c0, t0 = time.thread_time(), time.perf_counter()
        body()
        return time.perf_counter() - t0, time.thread_time() - c0
    return side


@dataclass(frozen=True)
class Paired:
    """Per-item seconds of each side's passes (wall and this thread's CPU time), pair by pair."""

    a: np.ndarray
    b: np.ndarray
    a_cpu: np.ndarray
    b_cpu: np.ndarray

    @property
    def pairs(self) -> int:
        return len(self.a)

    def ratio(self) -> float:
        """The median over pairs of a / b."""
        return float(np.median(self.a / self.b))

    def ratio_cpu(self) -> float:
        return float(np.median(self.a_cpu / self.b_cpu))

    def ratio_best(self) -> float:
        """a's best pass over b's best pass."""
        return float(self.a.min() / self.b.min())


def alternate(a, b, a_items: int, b_items: int, seconds: float, min_pairs: int = 5) -> Paired:
    """Passes of the sides ``a`` and ``b`` (each ``side() -> (wall, cpu)`` seconds of one pass, see
    :func:`timed`; a pass of ``a`` covers ``a_items`` items, one of ``b`` ``b_items``) by turns, a, b,
    b, a, ..., after one warm-up pass of each, until both have run ``seconds`` in all and there are
    at least ``min_pairs`` pairs."""
    a(), b()
    rows: list[tuple[float, float, float, float]] = []
    total = 0.0
    while len(rows) < min_pairs or total < seconds:
        if len(rows) % 2 == 0:
            (wa, ca), (wb, cb) = a(), b()
        else:
            (wb, cb), (wa, ca) = b(), a()
        rows.append((wa / a_items, wb / b_items, ca / a_items, cb / b_items))
        total += wa + wb
    wa, wb, ca, cb = (np.array(col) for col in zip(*rows))
    return Paired(wa, wb, ca, cb)
