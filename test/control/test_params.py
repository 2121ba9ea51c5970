"""Parameter schemas (nn_controllers.params) and ROS-style parameter files (arm_interfaces.param_file)."""
import math
from dataclasses import FrozenInstanceError, dataclass

import pytest

from arm_interfaces.param_file import node_parameters
from nn_controllers.registry import default_params_file
from nn_controllers.params import ParamSpec, build_config, param, schema


@dataclass(frozen=True)
class DemoConfig:
    gain: float = param(2.0, "a gain", 0.0, 10.0)
    order: int = param(3, "an order", 1, 8)
    enabled: bool = param(True, "a switch")
    mode: str = param("fast", "a mode", choices=("fast", "slow"))
    label: str = param("x", "free text")
    offset: float = param(0.0, "unbounded")

    def validate(self):
        if self.mode == "slow" and self.gain > 5.0:
            raise ValueError("slow mode needs gain <= 5")


def spec(name):
    return {s.name: s for s in schema(DemoConfig)}[name]


def test_schema_lists_declared_parameters_in_order():
    specs = schema(DemoConfig)
    assert [s.name for s in specs] == ["gain", "order", "enabled", "mode", "label", "offset"]
    g = specs[0]
    assert (g.default, g.low, g.high, g.description, g.read_only) == (2.0, 0.0, 10.0, "a gain", False)
    assert specs[3].choices == ("fast", "slow")


@pytest.mark.parametrize("name, value", [
    ("gain", 0.0), ("gain", 10.0), ("gain", 3), ("order", 1), ("order", 8), ("enabled", False),
    ("mode", "slow"), ("label", "anything"), ("offset", -1e300),
])
def test_check_accepts_good_values(name, value):
    assert spec(name).check(value) is None


@pytest.mark.parametrize("name, value, why", [
    ("gain", math.nan, "finite"),
    ("gain", math.inf, "finite"),
    ("gain", -math.inf, "finite"),
    ("offset", math.nan, "finite"),
    ("gain", -0.001, "below its minimum 0.0"),
    ("gain", 10.5, "above its maximum 10.0"),
    ("order", 0, "below its minimum"),
    ("order", 9, "above its maximum"),
    ("gain", "2.0", "must be a number"),
    ("gain", None, "must be a number"),
    ("gain", True, "must be a number"),            # a bool is not a number here
    ("order", 2.0, "must be an integer"),
    ("order", 2.5, "must be an integer"),
    ("enabled", 1, "true or false"),
    ("enabled", "true", "true or false"),
    ("mode", "medium", "must be one of fast, slow"),
    ("mode", 3, "must be a string"),
    ("label", 1.0, "must be a string"),
])
def test_check_rejects_bad_values_and_says_why(name, value, why):
    reason = spec(name).check(value)
    assert reason is not None and why in reason and name in reason


def test_negative_is_rejected_when_the_minimum_is_zero():
    s = ParamSpec("kp", 1.0, "gain", low=0.0)
    assert s.check(-1e-12) is not None
    assert s.check(0.0) is None


def test_build_config_defaults_overrides_and_int_to_float():
    assert build_config(DemoConfig, {}) == DemoConfig()
    cfg = build_config(DemoConfig, {"gain": 4, "mode": "slow"})
    assert cfg.gain == 4.0 and isinstance(cfg.gain, float) and cfg.mode == "slow"
    with pytest.raises(FrozenInstanceError):
        cfg.gain = 1.0
    # On top of a base config: unspecified values stay.
    cfg2 = build_config(DemoConfig, {"order": 5}, base=cfg)
    assert (cfg2.gain, cfg2.mode, cfg2.order) == (4.0, "slow", 5)


def test_build_config_rejects_unknown_names_listing_the_known():
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['gian'\].*known: .*'gain'"):
        build_config(DemoConfig, {"gian": 1.0})


@pytest.mark.parametrize("values, match", [
    ({"gain": math.nan}, "finite"), ({"gain": -1.0}, "minimum"), ({"mode": "medium"}, "one of"),
    ({"order": 1.5}, "integer"),
])
def test_build_config_rejects_bad_values(values, match):
    with pytest.raises(ValueError, match=match):
        build_config(DemoConfig, values)


def test_build_config_runs_the_cross_field_validation():
    with pytest.raises(ValueError, match="slow mode"):
        build_config(DemoConfig, {"mode": "slow", "gain": 6.0})
    base = build_config(DemoConfig, {"gain": 6.0})
    with pytest.raises(ValueError, match="slow mode"):
        build_config(DemoConfig, {"mode": "slow"}, base=base)


# -- parameter files --------------------------------------------------------------
PARAMS = """\
/**:
  ros__parameters:
    use_sim_time: true
    gain: 1.0
    nested:
      inner:
        depth: 3
      flag: false
joint_1_controller:
  ros__parameters:
    gain: 2.0
    nested:
      inner:
        depth: 4
/joint_2_controller:
  ros__parameters:
    gain: 5.0
"""


@pytest.fixture
def params_file(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text(PARAMS)
    return path


def test_node_section_overrides_the_wildcard_and_nested_keys_flatten(params_file):
    assert node_parameters(params_file, "joint_1_controller") == {
        "use_sim_time": True, "gain": 2.0, "nested.inner.depth": 4, "nested.flag": False}


def test_leading_slash_is_optional_both_ways(params_file):
    assert node_parameters(params_file, "joint_2_controller")["gain"] == 5.0
    assert node_parameters(params_file, "/joint_2_controller")["gain"] == 5.0
    assert node_parameters(params_file, "/joint_1_controller")["gain"] == 2.0


def test_other_nodes_get_only_the_wildcard(params_file):
    assert node_parameters(params_file, "joint_3_controller") == {
        "use_sim_time": True, "gain": 1.0, "nested.inner.depth": 3, "nested.flag": False}


def test_empty_file_gives_nothing(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert node_parameters(path, "x") == {}


@pytest.mark.parametrize("text", ["- just\n- a list\n", "x:\n  gain: 1.0\n"])
def test_malformed_parameter_files_are_refused(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError):
        node_parameters(path, "x")


@pytest.mark.parametrize("controller", ["pid", "computed_torque"])
def test_bundled_parameter_files_exist_and_parse(controller):
    path = default_params_file(controller)
    assert path.is_file()
    node = "arm_controller" if controller == "computed_torque" else "joint_1_controller"
    assert node_parameters(path, node)
