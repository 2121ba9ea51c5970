"""What the simulator makes of one ``/joint_commands`` message, without ROS.

A command message is judged whole, before anything of it is applied: if any
entry is invalid - a joint name it does not know, a joint named twice, a
non-finite effort, names and efforts of different lengths, a stamp off the
sampling grid or ahead of the current sample - the message is :class:`Refused`
and nothing of it reaches the plant. A controller that emits NaN for one joint
is broken, and its other outputs are not trusted either; merging the valid
entries of two partly refused messages would integrate a sample with efforts
nobody sent together.

A valid message stamped with an earlier sample (a late or repeated answer) is
:class:`Stale`: counted, never applied, not a refusal. A valid message for the
current sample is :class:`Accepted` with its ``(joint index, effort)`` entries.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence, Union


@dataclass(frozen=True)
class Accepted:
    """A valid command for the current sample ``k``: ``entries`` are ``(joint index, effort)``."""

    k: int
    entries: tuple[tuple[int, float], ...]


@dataclass(frozen=True)
class Stale:
    """A valid command answering sample ``k``, earlier than the current one: not applied."""

    k: int


@dataclass(frozen=True)
class Refused:
    """An invalid command, refused whole; ``reason`` says why (for the log)."""

    reason: str


Verdict = Union[Accepted, Stale, Refused]


def validate_command(names: Sequence[str], efforts: Sequence[float], t_ns: int, period_ns: int,
                     current: int, index: Mapping[str, int]) -> Verdict:
    """Judge one command message stamped ``t_ns`` while the plant waits for sample ``current``.

    ``index`` maps the plant's joint names to their positions. The first
    problem found is the reason of the refusal; a message is refused once,
    however many of its entries are bad.
    """
    if len(names) > len(index) or len(efforts) > len(index):
        # Sizes first: a message of 10^6 names is refused for what its header says.
        return Refused(f"command for {len(names)} joints refused: the plant has {len(index)} "
                       f"({', '.join(index)}), and each may be named once")
    if len(names) != len(efforts):
        return Refused(f"{_who(names)} refused: {len(names)} names and {len(efforts)} efforts")
    k, rest = divmod(t_ns, period_ns)
    if rest:
        return Refused(f"{_who(names)} refused: stamp {t_ns} ns is not a multiple of the control period "
                       f"{period_ns} ns")
    joints = [index.get(n) for n in names]
    if None in joints:
        unknown = next(n for n, i in zip(names, joints) if i is None)
        return Refused(f"{_who(names)} refused: unknown joint {unknown!r}; joints are {', '.join(index)}")
    if len(set(joints)) != len(joints):
        seen: set = set()
        twice = sorted({n for n in names if n in seen or seen.add(n)})
        return Refused(f"{_who(names)} refused: joint {twice[0]!r} named more than once")
    efforts = [float(u) for u in efforts]
    if not all(map(math.isfinite, efforts)):
        name, effort = next((n, u) for n, u in zip(names, efforts) if not math.isfinite(u))
        return Refused(f"{_who(names)} refused: non-finite effort {effort!r} for {name} at sample {k}")
    if k > current:
        return Refused(f"{_who(names)} refused: stamped for sample {k}, ahead of the current sample {current}")
    if k < current:
        return Stale(k)
    return Accepted(k, tuple(zip(joints, efforts)))


def _who(names) -> str:
    """What a refusal calls the message (built only for a refusal: a valid command is the common case)."""
    return f"command for {', '.join(names) or 'no joint'}"
