"""Property-based: any scenario mapping either loads or raises the one ScenarioError, naming a key.

Mappings are generated around a valid scenario - every key may be replaced by
a value of the wrong type, NaN or infinity, a huge or tiny number, text or a
boolean, dropped, or joined by an unknown key - and written to a YAML file,
so the file loader is exercised too. Bounded (``max_examples``) to stay fast.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stanford_arm_sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario

KEYS = ("name", "description", "excites", "duration", "start", "start_cartesian", "initial_position",
        "initial_cartesian", "preamble", "segments", "events", "type", "amplitude", "cycles", "frequency", "to",
        "to_cartesian", "at", "natural_frequency", "time", "mass", "side", "samples", "a scenario")

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, 1e9, -1.0, 0.004, 3600.0, 3600.5, 0.5, 1.0]),
    st.integers(min_value=-10**12, max_value=10**12))
scalars = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=8),
                    st.sampled_from(["big", "abc", "1e9", " ", "", "nan", "inf"]))
vectors = st.one_of(st.lists(numbers, min_size=0, max_size=4), st.lists(scalars, min_size=3, max_size=3))
values = st.one_of(scalars, vectors, st.dictionaries(st.sampled_from(KEYS), scalars, max_size=3))

segment = st.fixed_dictionaries(
    {"type": st.sampled_from(["hold", "quintic", "parabolic", "cosine", "step", "spline"]),
     "duration": st.one_of(numbers, st.just(0.5))},
    optional={"to": st.one_of(vectors, st.just([0.2, 1.0, 0.7])), "amplitude": st.one_of(vectors, numbers),
              "cycles": st.one_of(vectors, numbers), "frequency": st.one_of(vectors, numbers),
              "at": numbers, "natural_frequency": numbers, "to_cartesian": vectors, "extra": scalars})
event = st.fixed_dictionaries(
    {"type": st.sampled_from(["grasp", "release", "power_failure", "earthquake"]), "time": numbers},
    optional={"mass": numbers, "side": numbers, "samples": st.one_of(st.integers(-3, 10**7), numbers)})

BASE = {"name": "prop", "description": "generated", "duration": 1.0, "start": [0.0, 0.8, 0.6],
        "preamble": {"duration": 0.2, "amplitude": [0.01, 0.01, 0.005]},
        "segments": [{"type": "quintic", "duration": 0.8, "to": [0.2, 1.0, 0.7]}],
        "events": [{"type": "grasp", "time": 0.5, "mass": 1.0, "side": 0.1}]}


@st.composite
def scenario_mappings(draw):
    data = dict(BASE)
    for key in draw(st.lists(st.sampled_from(list(BASE) + ["initial_position", "start_cartesian", "excites"]),
                             max_size=4, unique=True)):
        kind = draw(st.sampled_from(["drop", "value", "segments", "events"]))
        if kind == "drop":
            data.pop(key, None)
        elif kind == "segments":
            data["segments"] = draw(st.lists(segment, max_size=3))
        elif kind == "events":
            data["events"] = draw(st.lists(event, max_size=3))
        else:
            data[key] = draw(values)
    if draw(st.booleans()):
        data[draw(st.text(min_size=1, max_size=6))] = draw(scalars)
    return data


def _yaml_safe(data) -> bool:
    try:
        yaml.safe_dump(data)
        return True
    except yaml.YAMLError:
        return False


@pytest.mark.slow
@settings(max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_mappings())
def test_a_mapping_loads_or_raises_scenario_error_naming_the_file_and_a_key(data):
    try:
        scenario = parse_scenario(data, source="gen.yaml")
    except ScenarioError as exc:
        text = str(exc)
        assert text.startswith("gen.yaml: "), text
        assert "\n" not in text.strip(), text
        assert any(key in text for key in KEYS + ("segment", "event", "mapping", "limits")), text
        return
    assert isinstance(scenario, Scenario)
    assert math.isfinite(scenario.duration) and 0 < scenario.duration <= 3600
    assert np.all(np.isfinite(scenario.reference(0.01).position))


@settings(max_examples=50, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(scenario_mappings())
def test_the_same_from_a_file(tmp_path, data):
    if not _yaml_safe(data):
        return
    path = tmp_path / "gen.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        load_scenario(str(path))
    except ScenarioError as exc:
        assert str(exc).startswith(f"{path}: "), str(exc)
