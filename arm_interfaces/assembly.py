"""Gathering the messages of one sample from several topics, whatever order DDS delivers them in."""
from __future__ import annotations

from typing import Callable

from .messages import sample_of


class SampleAssembler:
    """Collects one message per part for each sample k (keyed by the header stamp) and
    calls ``on_complete(k, parts)`` once all ``parts`` of k are in; older incomplete
    samples are dropped then, since lockstep never goes back."""

    def __init__(self, parts, period_ns: int, on_complete: Callable[[int, dict], None],
                 on_error: Callable[[str], None]):
        self.parts = frozenset(parts)
        self.period_ns = period_ns
        self.on_complete = on_complete
        self.on_error = on_error
        self.pending: dict[int, dict] = {}

    def add(self, part: str, msg) -> None:
        try:
            k = sample_of(msg.header.stamp, self.period_ns)
        except ValueError as exc:
            self.on_error(f"{part} message ignored: {exc}")
            return
        slot = self.pending.setdefault(k, {})
        slot[part] = msg
        if self.parts <= slot.keys():
            del self.pending[k]
            for old in [j for j in self.pending if j < k]:
                del self.pending[old]
            self.on_complete(k, slot)
