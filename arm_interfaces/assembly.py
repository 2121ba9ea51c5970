"""Gathering the messages of one sample from several topics, whatever order DDS delivers them in."""
from __future__ import annotations

from typing import Callable

from .messages import check_sample_message, sample_index

# Refusals logged one by one; after that only counted, so that a flood of forged messages cannot
# flood the log too.
LOGGED = 5


def log_refusal(count: int, why: str, log: Callable[[str], None]) -> None:
    """Log the ``count``-th refusal, ``why``, if it is among the first :data:`LOGGED` (the last of
    them says that further ones are only counted); the caller counts them all."""
    if count <= LOGGED:
        log(f"{why}; further ones are only counted" if count == LOGGED else why)


class SampleAssembler:
    """Collects one message per part for each sample k (keyed by the header stamp; for the
    header-less /arm_status/values by its first number, :func:`~.messages.sample_index`) and
    calls ``on_complete(k, parts)`` once all ``parts`` of k are in; older incomplete
    samples are dropped then, since lockstep never goes back. ``checks``: part -> a function of
    a message that returns (k, what to slot for it) or raises ValueError, for a part whose
    messages need more than :func:`~.messages.check_sample_message` knows (a controller's
    values, checked against its layout). ``readers``: part -> a function that turns what a raw
    subscription took (bytes) into the message, or raises ValueError (the state:
    :meth:`arm_interfaces.cdr.JointStateReader.read`)."""

    LOGGED = LOGGED

    def __init__(self, parts, period_ns: int, on_complete: Callable[[int, dict], None],
                 on_error: Callable[[str], None], joints=None, checks=None, readers=None):
        self.parts = frozenset(parts)
        self.period_ns = period_ns
        self.on_complete = on_complete
        self.on_error = on_error
        self.joints = None if joints is None else tuple(joints)
        self.checks = dict(checks or {})
        self.readers = dict(readers or {})
        self.pending: dict[int, dict] = {}
        self.refused = 0

    def refuse(self, why: str) -> None:
        """Count (and, the first few, log) a message refused here or by the node itself."""
        self.refused += 1
        log_refusal(self.refused, why, self.on_error)

    def refused_summary(self) -> str | None:
        """The line a node logs as it finishes if it skipped any message (None if it did not)."""
        if not self.refused:
            return None
        return f"{self.refused} message(s) ignored in all: not a sample's message as the graph publishes it"

    def add(self, part: str, msg) -> None:
        """Slot ``msg`` as ``part`` of its sample. A message that is not what the simulator
        or a controller publishes (given ``joints``: see check_sample_message) is counted
        and skipped: it never replaces a good one, and never reaches a law."""
        try:
            read = self.readers.get(part)
            if read is not None:
                msg = read(msg)
            check = self.checks.get(part)
            if check is not None:
                k, msg = check(msg)
            else:
                k = sample_index(msg, self.period_ns)
                if self.joints is not None:
                    check_sample_message(msg, self.joints)
        except ValueError as exc:
            self.refuse(f"{part} message ignored: {exc}")
            return
        slot = self.pending.setdefault(k, {})
        slot[part] = msg
        if self.parts <= slot.keys():
            del self.pending[k]
            for old in [j for j in self.pending if j < k]:
                del self.pending[old]
            self.on_complete(k, slot)
