"""The parameter schema every node declares from (arm_interfaces.param_schema)."""
from __future__ import annotations

from dataclasses import dataclass

import pytest

from arm_interfaces.param_schema import accepted_config, build_config, param, range_text, schema


@dataclass(frozen=True)
class Example:
    gain: float = param(1.0, "a gain", 0.0, 10.0)
    count: int = param(3, "a count", 0, 5, read_only=True)
    mode: str = param("a", "a mode", choices=("a", "b"))
    weights: tuple = param((0.0, 0.0), "per joint", 0.0, 1.0)
    names: tuple = param(("x",), "names", choices=("x", "y"))

    def validate(self):
        if self.mode == "b" and self.count == 0:
            raise ValueError("mode b needs a count")


def test_the_schema_lists_every_field_in_order_with_its_metadata():
    specs = schema(Example)
    assert [s.name for s in specs] == ["gain", "count", "mode", "weights", "names"]
    assert specs[1].read_only and not specs[0].read_only
    assert [range_text(s) for s in specs] == ["[0, 10]", "[0, 5]", "a \\| b", "[0, 1]", "x \\| y"]


@pytest.mark.parametrize("values, reason", [
    ({"gain": 11.0}, "gain = 11.0 is above its maximum 10.0"),
    ({"count": 1.5}, "count must be an integer"),
    ({"mode": "c"}, "mode must be one of a, b"),
    ({"weights": 0.5}, "weights must be a list"),
    ({"weights": [0.5, 2.0]}, "weights[] = 2.0 is above its maximum 1.0"),
    ({"names": ["z"]}, "names[] must be one of x, y"),
    ({"mode": "b", "count": 0}, "mode b needs a count"),
    ({"other": 1}, "unknown parameter(s) ['other']"),
])
def test_a_bad_value_is_refused_with_its_reason(values, reason):
    with pytest.raises(ValueError) as exc:
        build_config(Example, values)
    assert reason in str(exc.value)


def test_ints_are_taken_for_floats_and_lists_for_tuples():
    cfg = build_config(Example, {"gain": 2, "weights": [1, 0.5]})
    assert cfg.gain == 2.0 and type(cfg.gain) is float and cfg.weights == (1.0, 0.5)
    assert accepted_config(Example, {"weights": [0, 1]}, base=cfg) == Example(gain=2.0, weights=(0.0, 1.0))
