"""The laws' diagnostics records (arm_interfaces.diagnostics): layout, wire form both ways, mapping view."""
from __future__ import annotations

import dataclasses
import math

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


def test_a_record_round_trips_through_its_wire_form_bit_for_bit():
    d = MracDiagnostics(variant=3, a1=0.1 + 0.2, b0=-1e-300, prediction_error=math.nan, command=1 / 3,
                        s=-0.0, desired_velocity=5e-324, held=True, switched=False)
    text = d.encode()
    assert list(text) == list(MracDiagnostics.names())
    assert text["variant"] == "3" and text["held"] == "True" and text["a1"] == repr(0.1 + 0.2)
    back = MracDiagnostics.decode(dict(text, extra="ignored"))
    for name in ("a1", "b0", "command", "s", "desired_velocity"):
        assert math.copysign(1.0, back[name]) == math.copysign(1.0, d[name]) and back[name] == d[name], name
    assert math.isnan(back.prediction_error)
    assert (back.variant, back.held, back.switched) == (3, True, False)
    assert type(back.variant) is int and type(back.held) is bool


def test_decoding_a_foreign_status_names_what_is_missing_or_malformed():
    with pytest.raises(ValueError, match="MracDiagnostics: missing variant, a1"):
        MracDiagnostics.decode({"error": "0.5"})
    good = MracDiagnostics().encode()
    with pytest.raises(ValueError, match="variant must be an int, got '2.5'"):
        MracDiagnostics.decode(dict(good, variant="2.5"))
    with pytest.raises(ValueError, match="held must be True or False, got '1'"):
        MracDiagnostics.decode(dict(good, held="1"))
    with pytest.raises(ValueError, match="a1 must be a float"):
        MracDiagnostics.decode(dict(good, a1="fast"))


def test_a_record_reads_as_a_mapping_of_its_fields():
    d = PidDiagnostics(error=0.25)
    assert d["error"] == 0.25 and d.get("missing", 7) == 7 and "error" in d and len(d) == 1
    assert dict(d) == {"error": 0.25}
    with pytest.raises(KeyError):
        d["missing"]
    assert dict(NoDiagnostics()) == {} and NoDiagnostics().encode() == {}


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
        assert a.encode() == b.encode() and vars(a) == vars(b)
        with pytest.raises(dataclasses.FrozenInstanceError):
            b.__setattr__(next(iter(vars(b)), "x"), 1)

    @dataclasses.dataclass(frozen=True)
    class Checked(d.Diagnostics):
        x: float = d.diag_field("1")

        def __post_init__(self):
            pass

    with pytest.raises(TypeError, match="positional"):
        Checked.positional()
