"""The Chapter 3 forgetting-factor and sensor-noise probes run through the sweep runner
(arm_graph.sweep) and give the numbers of the committed report (docs/chapter3/metrics.json)."""
import json
from pathlib import Path

import pytest

from arm_studies import chapter3
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import load_scenario

pytestmark = pytest.mark.slow   # runs Chapter 3 probes through the sweep runner (`make test-fast` leaves it out)

METRICS = Path(__file__).resolve().parents[2] / "docs" / "chapter3" / "metrics.json"
SCENARIOS = ("step", "unknown_load")
PROBES = {p.key: p for p in chapter3.PROBES}


@pytest.fixture(scope="module")
def report():
    return json.loads(METRICS.read_text())


@pytest.mark.parametrize("key, controllers", [
    ("forgetting_0.90", chapter3.ADAPTIVE),
    ("noise_1", chapter3.CONTROLLERS),
])
def test_probe_through_the_runner_gives_the_report_numbers(report, key, controllers):
    plant = PlantConfig().validate()
    scenarios = [load_scenario(s) for s in SCENARIOS]
    got = chapter3.probe_metrics(PROBES[key], scenarios, list(controllers), plant, report["inputs"]["band"])
    want = {(m["scenario"], m["controller"]): m for m in report["probes"]["settings"][key]["runs"]}
    assert len(got) == len(SCENARIOS) * len(controllers)
    for m in got:
        assert chapter3.compact(m) == want[(m["scenario"], m["controller"])], (m["scenario"], m["controller"])


def test_plant_sensor_noise_is_the_old_noise_wrapper_bit_for_bit():
    """The runner's noise (PlantConfig sensor noise, seed 0) equals the controller wrapper the probe
    used by hand: every metric, every controller."""
    plant = PlantConfig().validate()
    scenario = load_scenario("unknown_load")
    probe = PROBES["noise_0.1"]
    through_runner = chapter3.probe_metrics(probe, [scenario], list(chapter3.CONTROLLERS), plant, chapter3.BAND)
    # The probes' reading: the torque-driven plant, the estimators told the commanded input.
    reading = next(r for r in chapter3.READINGS if r.key == chapter3.PROBE_READING)
    for c, m in zip(chapter3.CONTROLLERS, through_runner):
        log, _ = chapter3.run(scenario, c, plant, probe, reading=reading)
        assert m == chapter3.clean_metrics(log, scenario.name, c, chapter3.BAND), c
