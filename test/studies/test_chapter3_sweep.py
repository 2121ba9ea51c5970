"""The Chapter 3 forgetting-factor and sensor-noise probes run through the sweep runner
(arm_graph.sweep) and give the numbers of the committed report (docs/chapter3/metrics.json)."""
import json
from pathlib import Path

import pytest

from arm_studies.chapter3 import runs
from arm_studies.chapter3.readings import LEDGER
from stanford_arm_sim.scenario import load_scenario

pytestmark = pytest.mark.slow   # runs Chapter 3 probes through the sweep runner (`make test-fast` leaves it out)

METRICS = Path(__file__).resolve().parents[2] / "docs" / "chapter3" / "metrics.json"
SCENARIOS = ("step", "unknown_load")
PROBES = {key: (extra, noise) for key, _, extra, noise in LEDGER.value("probes")}
ADAPTIVE, CONTROLLERS = LEDGER.value("adaptive"), LEDGER.value("controllers")


@pytest.fixture(scope="module")
def report():
    return json.loads(METRICS.read_text())


@pytest.mark.parametrize("key, controllers", [
    ("forgetting_0.90", ADAPTIVE),
    ("noise_1", CONTROLLERS),
])
def test_probe_through_the_runner_gives_the_report_numbers(report, key, controllers):
    scenarios = [load_scenario(s) for s in SCENARIOS]
    got = runs.probe_metrics(*PROBES[key], scenarios, list(controllers), LEDGER)
    want = {(m["scenario"], m["controller"]): m for m in report["probes"]["settings"][key]["runs"]}
    assert len(got) == len(SCENARIOS) * len(controllers)
    for m in got:
        assert runs.compact(m) == want[(m["scenario"], m["controller"])], (m["scenario"], m["controller"])


def test_plant_sensor_noise_is_the_old_noise_wrapper_bit_for_bit():
    """The runner's noise (PlantConfig sensor noise, seed 0) equals the controller wrapper the probe
    used by hand: every metric, every controller."""
    scenario = load_scenario("unknown_load")
    extra, noise = PROBES["noise_0.1"]
    through_runner = runs.probe_metrics(extra, noise, [scenario], list(CONTROLLERS), LEDGER)
    # The probes' reading: the torque-driven plant, the estimators told the commanded input.
    changes = next(ch for key, _, ch in LEDGER.value("readings") if key == LEDGER.value("probe_reading"))
    settings = runs.settings_of(LEDGER)
    for c, m in zip(CONTROLLERS, through_runner):
        log, _ = runs.run(scenario, c, settings, changes, extra, noise)
        assert m == runs.clean_metrics(log, scenario.name, c, settings["band"]), c
