"""The laws' diagnostics records (arm_interfaces.diagnostics): layout, numbers both ways, mapping view."""
from __future__ import annotations

import dataclasses
import math
import re
import struct
from array import array

import pytest

from arm_interfaces.diagnostics import (Diagnostics, DnnDiagnostics, MracDiagnostics, NoDiagnostics,
                                        PidDiagnostics, VscDiagnostics)

RECORDS = (NoDiagnostics, PidDiagnostics, MracDiagnostics, DnnDiagnostics, VscDiagnostics)


@pytest.mark.parametrize("cls", RECORDS)
def test_the_layout_is_the_fields_in_order_each_with_a_unit(cls):
    assert issubclass(cls, Diagnostics) and dataclasses.is_dataclass(cls)
    layout = cls.layout()
    assert [n for n, _ in layout] == [f.name for f in dataclasses.fields(cls)] == list(cls())
    assert all(isinstance(u, str) and u for _, u in layout)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(cls(), "x", 1)


def test_mrac_layout_is_what_the_rule_base_reads():
    assert MracDiagnostics.layout()[:6] == (("variant", "1"), ("a1", "1"), ("b0", "v/u"),
                                            ("prediction_error", "v"), ("command", "u"), ("s", "v"))


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


# Floats at the edges of float64 (NaN with a payload and a sign, the infinities, -0.0, the smallest
# subnormal, the largest finite): each must come back with the same bits.
EDGE_FLOATS = (0.1 + 0.2, -0.0, 5e-324, -1.7976931348623157e308, math.inf, -math.inf, math.nan,
               struct.unpack("<d", b"\x01\x00\x00\x00\x00\x00\xf8\xff")[0])


def _edge_record(cls, i: int):
    """A record of ``cls`` whose floats are edge values (shifted by ``i``), ints large, flags set."""
    values = []
    for j, (f, kind) in enumerate(zip(dataclasses.fields(cls), cls.kinds())):
        values.append(EDGE_FLOATS[(i + j) % len(EDGE_FLOATS)] if kind == "float" else
                      (i + j) % 2 == 0 if kind == "bool" else
                      2**53 - j if kind == "count" else -(2**53) + j)
    return cls(*values)


@pytest.mark.parametrize("cls", RECORDS)
def test_every_record_round_trips_through_its_numbers_bit_for_bit(cls):
    """to_numbers / from_numbers (the form of /<node>/status/values): float64 per field, a float
    with its bits (NaN payload and sign, -0.0, subnormals, the infinities: a law may report
    them), an int or a count up to 2^53 exact, a flag as 0.0 or 1.0; back as the field's type."""
    assert len(cls.kinds()) == len(cls.layout())
    assert set(cls.kinds()) <= {"float", "int", "count", "bool"}
    for i in range(len(EDGE_FLOATS)):
        d = _edge_record(cls, i)
        numbers = d.to_numbers()
        assert len(numbers) == len(cls.layout()) and all(type(x) is float for x in numbers)
        back = cls.from_numbers(numbers)
        assert type(back) is cls
        for name, kind in zip(cls.names(), cls.kinds()):
            a, b = d[name], back[name]
            assert type(b) is {"float": float, "bool": bool}.get(kind, int), name
            assert (_bits(a) == _bits(b)) if kind == "float" else (a == b), (name, a, b)
        # Through the wire's array of doubles too (what a Float64MultiArray holds).
        assert [_bits(x) for x in cls.from_numbers(array("d", numbers)).to_numbers()] == [_bits(x) for x in numbers]


def test_the_mrac_numbers_are_its_fields_in_order():
    d = MracDiagnostics(variant=3, a1=0.1 + 0.2, b0=-1e-300, prediction_error=math.nan, command=1 / 3,
                        s=-0.0, desired_velocity=5e-324, held=True, switched=False)
    n = d.to_numbers()
    assert n[0] == 3.0 and n[1] == 0.1 + 0.2 and math.isnan(n[3]) and n[7:] == [1.0, 0.0]
    assert MracDiagnostics.kinds() == ("int", "float", "float", "float", "float", "float", "float", "bool", "bool")
    assert DnnDiagnostics.kinds()[5:8] == ("count", "count", "count")


def test_numbers_from_the_wire_that_are_not_the_record_are_refused_in_one_line():
    good = MracDiagnostics(variant=2).to_numbers()
    refusals = {
        "MracDiagnostics: 8 numbers; 9 (variant, a1": good[:-1],
        "MracDiagnostics: 10 numbers": good + [0.0],
        "variant = 2.5; an integer expected": [2.5, *good[1:]],
        "variant = nan; an integer expected": [math.nan, *good[1:]],
        "variant = inf; an integer expected": [math.inf, *good[1:]],
        "variant = 1.8014398509481984e+16; an integer expected": [2.0**54, *good[1:]],
        "held = 0.5; 0 or 1 expected": [*good[:7], 0.5, 0.0],
        "switched = nan; 0 or 1 expected": [*good[:8], math.nan],
    }
    for message, numbers in refusals.items():
        with pytest.raises(ValueError, match=re.escape(message)) as e:
            MracDiagnostics.from_numbers(numbers)
        assert "\n" not in str(e.value)
    counts = DnnDiagnostics().to_numbers()
    counts[5] = -1.0
    with pytest.raises(ValueError, match=re.escape("DnnDiagnostics.floor_hits = -1.0; an integer >= 0 expected")):
        DnnDiagnostics.from_numbers(counts)
    with pytest.raises(ValueError, match="NoDiagnostics: 1 numbers; 0 \\(none\\) expected"):
        NoDiagnostics.from_numbers([0.0])
    assert NoDiagnostics.from_numbers([]) == NoDiagnostics() and NoDiagnostics().to_numbers() == []


def test_a_record_reads_as_a_mapping_of_its_fields():
    d = PidDiagnostics(error=0.25)
    assert d["error"] == 0.25 and d.get("missing", 7) == 7 and "error" in d and len(d) == 1
    assert dict(d) == {"error": 0.25}
    with pytest.raises(KeyError):
        d["missing"]
    assert dict(NoDiagnostics()) == {}


def test_the_positional_constructor_builds_the_same_record():
    """positional(): every field by position, the record the dataclass __init__ builds (equal, same hash,
    repr and encoding, still frozen); refused for a record that is not a plain frozen one."""
    import dataclasses

    from arm_interfaces import diagnostics as d

    for cls in (d.PidDiagnostics, d.MracDiagnostics, d.DnnDiagnostics, d.VscDiagnostics, d.NoDiagnostics):
        values = [0.5 * (i + 1) if f.type == "float" else (i % 2 == 0 if f.type == "bool" else i)
                  for i, f in enumerate(dataclasses.fields(cls))]
        a, b = cls(*values), cls.positional()(*values)
        assert type(b) is cls and a == b and hash(a) == hash(b) and repr(a) == repr(b)
        assert a.to_numbers() == b.to_numbers() and vars(a) == vars(b)
        with pytest.raises(dataclasses.FrozenInstanceError):
            b.__setattr__(next(iter(vars(b)), "x"), 1)

    @dataclasses.dataclass(frozen=True)
    class Checked(d.Diagnostics):
        x: float = d.diag_field("1")

        def __post_init__(self):
            pass

    with pytest.raises(TypeError, match="positional"):
        Checked.positional()
