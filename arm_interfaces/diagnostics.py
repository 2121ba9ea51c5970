"""What each control law reports besides its command at sample k: a typed record per law.

A law's :meth:`step` returns one of these frozen dataclasses (``ControlOutput.diagnostics``);
the controller node sends it as numbers on ``/<node>/status/values`` with
:meth:`Diagnostics.to_numbers` (after the sample index and the command), and whoever reads
that topic (the supervisor node, a bag report) rebuilds the same record, bit for bit, with
:meth:`Diagnostics.from_numbers` (float64 all the way: a float, NaN and the infinities
included, an int or a count below 2^53 and a flag as 0 or 1 are exact). So the engine's
supervisor and the graph's see equal records, and no reader restates a law's fields by hand.

:meth:`Diagnostics.layout` is the record's wire layout: its fields in order, each with its
unit (the controller latches it once on ``/<node>/status/layout``). Units are written in the
joint's own units, since a decentralized law runs on a revolute joint (rad, rad/s, N m) or on
the prismatic joint 3 (m, m/s, N): ``q`` is a joint position unit, ``v`` = ``q/s`` a joint
velocity unit, ``u`` an effort unit (N m or N; V with the ``dc_motor`` actuator), ``1`` a pure
number, ``count`` a cumulative count, ``bool`` a flag.

A record is also read as a mapping of its field names (``diag["a1"]``, ``diag.get(...)``),
which is how the decision units and the studies index it.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import lru_cache
from operator import attrgetter

from .records import positional

# Integers travel as float64: exact up to 2^53.
MAX_EXACT_INT = 2**53


def diag_field(unit: str, default=0.0):
    """A diagnostics field with its unit (see the module docstring for the notation)."""
    return field(default=default, metadata={"unit": unit})


class Diagnostics(Mapping):
    """Base of the records: a frozen dataclass whose fields are the diagnostics, in order."""

    @classmethod
    def layout(cls) -> tuple[tuple[str, str], ...]:
        """``((name, unit), ...)``: the fields in declaration order, the record's wire layout."""
        return tuple((f.name, f.metadata["unit"]) for f in fields(cls))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def positional(cls):
        """A constructor of the record from every field's value, positionally in field order (no
        defaults): the same record as ``cls(*values)``, without the frozen dataclass ``__init__``'s
        per-field ``object.__setattr__`` (about 60 % of building a 16-field record, which a law
        does every sample; :func:`arm_interfaces.records.positional`)."""
        return positional(cls)

    def __getitem__(self, key: str):
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self.__dataclass_fields__)

    def __len__(self) -> int:
        return len(self.__dataclass_fields__)

    @classmethod
    def kinds(cls) -> tuple[str, ...]:
        """Each field's kind in order: ``float``, ``int``, ``count`` (an int >= 0) or ``bool``."""
        return _kinds(cls)

    def to_numbers(self) -> list[float]:
        """The record as float64 numbers in field order (a flag as 1.0 or 0.0), for
        ``/<node>/status/values``; :meth:`from_numbers` gives it back, bit for bit."""
        return list(map(float, _getter(type(self))(self)))

    @classmethod
    def from_numbers(cls, numbers):
        """The record from its :meth:`to_numbers` form (numbers off the wire, not trusted):
        ValueError in one line unless there is exactly one number per field (compared before
        anything is read), each int integral and below 2^53 in size (a count not negative)
        and each flag 0 or 1. A float field takes any float64, NaN and the infinities too:
        a law may report them (the text form, a ``repr``, carried them as well)."""
        names, kinds, make = _spec(cls)
        if len(numbers) != len(kinds):
            raise ValueError(f"{cls.__name__}: {len(numbers)} numbers; {len(kinds)} "
                             f"({', '.join(names) or 'none'}) expected")
        return make(*typed_numbers(cls.__name__, names, kinds, numbers))


def typed_numbers(what: str, names, kinds, numbers) -> list:
    """``numbers`` (as many as ``kinds``: the caller has compared) as the Python values of their
    kinds (see :meth:`Diagnostics.kinds`); ValueError naming ``what.name`` for one that is not
    of its kind. A float takes any float64, NaN and the infinities too."""
    values = list(map(float, numbers))
    for i, kind in enumerate(kinds):
        if kind == "float":
            continue
        v = values[i]
        if kind == "bool":
            if v != 0.0 and v != 1.0:
                raise ValueError(f"{what}.{names[i]} = {v!r}; 0 or 1 expected")
            values[i] = v == 1.0
        elif not (-MAX_EXACT_INT <= v <= MAX_EXACT_INT and v == int(v)) or (kind == "count" and v < 0):
            raise ValueError(f"{what}.{names[i]} = {v!r}; an integer{' >= 0' if kind == 'count' else ''} expected")
        else:
            values[i] = int(v)
    return values


@lru_cache(maxsize=None)
def _spec(cls):
    """(names, kinds, positional constructor) of a record type, looked up once."""
    return cls.names(), _kinds(cls), positional(cls)


@lru_cache(maxsize=None)
def _kinds(cls) -> tuple[str, ...]:
    return tuple("count" if f.type == "int" and f.metadata["unit"] == "count" else f.type for f in fields(cls))


@lru_cache(maxsize=None)
def _getter(cls):
    """The record's field values as a tuple, in field order, in one call."""
    names = [f.name for f in fields(cls)]
    if len(names) > 1:
        return attrgetter(*names)
    return (lambda d: ()) if not names else (lambda d, g=attrgetter(names[0]): (g(d),))


@dataclass(frozen=True)
class NoDiagnostics(Diagnostics):
    """A law that reports nothing but its command (computed torque)."""


@dataclass(frozen=True)
class PidDiagnostics(Diagnostics):
    error: float = diag_field("q")          # e = y_d - y


@dataclass(frozen=True)
class MracDiagnostics(Diagnostics):
    """The MRAC of Ch. 3 (nn_controllers/mrac.py): what the rule base of Sec. 3.4.2 reads."""

    variant: int = diag_field("1", 0)       # the variant in force at k (1..3, Sec. 3.4)
    a1: float = diag_field("1")             # a^_1 of the local model (3.4)
    b0: float = diag_field("v/u")           # b^_0 of the local model (3.4)
    prediction_error: float = diag_field("v")   # eps(k), (3.7)
    command: float = diag_field("u")        # u(k) of (3.15), before saturation
    s: float = diag_field("v")              # rule 4's s_i(k)
    desired_velocity: float = diag_field("v")   # y'_d(k+1) of (3.1)
    held: bool = diag_field("bool", False)  # a non-finite u: the last command held
    switched: bool = diag_field("bool", False)  # the variant changed at k


@dataclass(frozen=True)
class DnnDiagnostics(Diagnostics):
    """The dynamical-network controller of Sec. 4.5 (nn_controllers/dnn.py)."""

    phi: float = diag_field("v")            # phi^ of (4.19)
    psi: float = diag_field("v/u")          # psi^ of (4.19)
    prediction_error: float = diag_field("v")
    desired_velocity: float = diag_field("v")   # the target of (4.20)
    floored: bool = diag_field("bool", False)   # psi^ below psi_min: the floor used
    floor_hits: int = diag_field("count", 0)
    equilibrium_failures: int = diag_field("count", 0)
    equilibrium_iterations: int = diag_field("count", 0)
    held: bool = diag_field("bool", False)
    held_commands: int = diag_field("count", 0)
    command: float = diag_field("u")        # u(k) of (4.20)


@dataclass(frozen=True)
class VscDiagnostics(Diagnostics):
    """The sliding-mode controller of Ch. 5 (nn_controllers/vsc.py)."""

    s: float = diag_field("v")              # the sliding variable, (5.11) or (5.12)
    e1: float = diag_field("q")             # y_d - y
    e2: float = diag_field("v")             # y'_d - y'
    p: float = diag_field("v/s")            # the reaching gain of (5.6)
    w: float = diag_field("v/s")            # the switching term p sgn(s) (or NN_p's)
    slope: float = diag_field("1/s")        # c of the line in force (5.12)
    a: float = diag_field("v/s")            # a^p of (5.21)
    b: float = diag_field("v/(s u)")        # b^p of (5.21)
    phase: int = diag_field("1", 0)         # 0 reach, 1 slide, 2 push (Sec. 5.3.2)
    line: int = diag_field("1", 1)          # index of the line in force
    lines: int = diag_field("1", 1)         # lines planned, (5.18)
    reached_at: float = diag_field("s", -1.0)   # time s first changed sign (-1: not yet)
    s_sign_changes: int = diag_field("count", 0)
    u_variation: float = diag_field("u")    # total variation of u so far
    b_floor_hits: int = diag_field("count", 0)
    nonfinite: int = diag_field("count", 0)
