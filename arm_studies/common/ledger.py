"""The readings ledger of a study: every value or choice the dissertation does not fix, declared once.

A :class:`Reading` is a name, the value used, its source and the alternatives worth trying. The
source is one of three forms, checked when the reading is made:

* the OCR line that gives it (:func:`text`), quoted;
* a derivation from an equation of the text (:func:`derived`): ``derived from (5.10): ...``;
* ``assumed`` (:func:`assumed`): the text neither gives nor implies it.

A study's runs take their settings from :meth:`Ledger.value` only, which refuses a name the
ledger does not declare and remembers the names read, so that a test can ask
:meth:`Ledger.unused` whether every declared reading is used (and the refusal shows a number
with no entry). The page opens with :meth:`Ledger.markdown`.
"""
from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

from .tables import markdown_table

ASSUMED = "assumed"
_DERIVED = "derived from "
_TEXT = 'OCR: "'


class UnknownReading(KeyError):
    """A study asked for a value its ledger does not declare: a number with no entry."""

    def __str__(self) -> str:
        return self.args[0]


@dataclass(frozen=True)
class Reading:
    """One declared value: ``source`` is ``OCR: "<line>"``, ``derived from (x.y): <how>`` or ``assumed``;
    ``shown``: how the page writes the value (default: :func:`format_value`); ``what``: what it is."""

    name: str
    value: Any
    source: str
    alternatives: tuple = ()
    what: str = ""
    shown: str | None = None

    def __post_init__(self):
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"a reading needs a name: {self!r}")
        if not (self.source == ASSUMED or self.source.startswith(_DERIVED) or
                (self.source.startswith(_TEXT) and self.source.endswith('"') and len(self.source) > len(_TEXT) + 1)):
            raise ValueError(f"reading {self.name!r}: the source must be an OCR line, 'derived from ...' "
                             f"or 'assumed', not {self.source!r}")
        object.__setattr__(self, "alternatives", tuple(self.alternatives))

    @property
    def kind(self) -> str:
        """``text``, ``derived`` or ``assumed``."""
        if self.source == ASSUMED:
            return "assumed"
        return "derived" if self.source.startswith(_DERIVED) else "text"

    def cell(self) -> str:
        return self.shown if self.shown is not None else format_value(self.value)


def text(name: str, value, line: str, *, alternatives=(), what: str = "", shown: str | None = None) -> Reading:
    """A reading the text gives: ``line`` is the OCR line (or the part of it) that gives it."""
    return Reading(name, value, f'{_TEXT}{" ".join(line.split())}"', alternatives, what, shown)


def derived(name: str, value, equation: str, how: str, *, alternatives=(), what: str = "",
            shown: str | None = None) -> Reading:
    """A reading derived from an equation of the text, e.g. ``derived("p_line", 2.0, "(5.10)", "...")``."""
    return Reading(name, value, f"{_DERIVED}{equation}: {how}", alternatives, what, shown)


def assumed(name: str, value, *, alternatives=(), what: str = "", shown: str | None = None) -> Reading:
    """A reading the text does not fix: the project's choice."""
    return Reading(name, value, ASSUMED, alternatives, what, shown)


def format_value(value) -> str:
    """A value as the ledger table writes it: numbers with ``g``, sequences joined, mappings as ``k = v``."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} = {format_value(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(format_value(v) for v in value) + ")"
    return str(value)


@dataclass
class Ledger:
    """The readings of one study, in the order the page lists them."""

    study: str
    readings: tuple[Reading, ...]
    _used: set = field(default_factory=set, repr=False, compare=False)

    def __post_init__(self):
        self.readings = tuple(self.readings)
        names = [r.name for r in self.readings]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"{self.study}: readings declared twice: {', '.join(twice)}")
        self._by_name = {r.name: r for r in self.readings}

    def __contains__(self, name) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Reading:
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownReading(f"{self.study}: no reading {name!r} in the ledger "
                                 f"(declare it in the study's readings, with its source)") from None

    @property
    def names(self) -> list[str]:
        return [r.name for r in self.readings]

    def value(self, name: str):
        """The value of reading ``name``; raises :class:`UnknownReading` for an undeclared name."""
        reading = self[name]
        self._used.add(name)
        return reading.value

    def values(self, *names: str) -> tuple:
        return tuple(self.value(n) for n in names)

    def unused(self) -> list[str]:
        """The declared readings no :meth:`value` call has read (since :meth:`tracking`, or ever)."""
        return [n for n in self.names if n not in self._used]

    @contextmanager
    def tracking(self):
        """Forget the reads so far; yields the set of names read inside the block."""
        saved, self._used = self._used, set()
        try:
            yield self._used
        finally:
            self._used = saved | self._used

    def replaced(self, **values) -> Ledger:
        """A copy with some values replaced (an alternative reading); unknown names are refused."""
        for name in values:
            self[name]
        return Ledger(self.study, tuple(replace(r, value=values[r.name], shown=None) if r.name in values else r
                                        for r in self.readings))

    def one_at_a_time(self, names: Iterable[str] | None = None) -> list[tuple[str, Ledger]]:
        """The text's reading, then each declared alternative of each reading alone: ``(label, ledger)``."""
        out = [("text reading", self)]
        for name in (self.names if names is None else names):
            for alt in self[name].alternatives:
                out.append((f"{name} = {format_value(alt)}", self.replaced(**{name: alt})))
        return out

    def product(self, names: Iterable[str]) -> list[tuple[str, Ledger]]:
        """Every combination of the values and alternatives of ``names`` (the text's reading first)."""
        names = list(names)
        choices = [(self[n].value,) + self[n].alternatives for n in names]
        out = []
        for combo in itertools.product(*choices):
            label = ", ".join(f"{n} = {format_value(v)}" for n, v in zip(names, combo))
            out.append((label, self.replaced(**dict(zip(names, combo)))))
        return out

    def markdown(self) -> str:
        """The ledger as the table a page opens with."""
        rows = [[f"`{r.name}`", r.what, r.cell(), r.source,
                 ", ".join(format_value(a) for a in r.alternatives) or "-"] for r in self.readings]
        return markdown_table(["reading", "what", "value", "source", "alternatives"], rows)
