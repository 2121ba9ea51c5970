"""The README stays true: it lists every scenario, controller type, parameter and executable."""
from __future__ import annotations

import re
from pathlib import Path

from nn_controllers.registry import controller_names
from nn_controllers.params_doc import controller_table
from stanford_arm_sim.scenario import list_scenarios

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_starts_with_the_two_commands():
    first_block = README.split("```")[1]
    assert re.findall(r"^make (\w+)", first_block, re.M) == ["demo", "test"]


def test_readme_shows_every_scenario():
    for name, _ in list_scenarios():
        assert f"| `{name}` |" in README, name


def test_readme_parameter_tables_are_the_generated_ones():
    for name in controller_names():
        assert controller_table(name) in README, f"regenerate with python -m nn_controllers.params_doc ({name})"


def test_readme_names_every_executable():
    setup = (ROOT / "setup.py").read_text()
    for exe in re.findall(r'"(\w+) = [\w.]+:main"', setup):
        assert f"`{exe}`" in README, exe


def test_the_folder_make_demo_writes_into_ships():
    """`make demo` plots to bags/demo.png, and the launcher refuses an output in a folder that
    does not exist (checked before the run), so bags/ must be there in a fresh clone."""
    assert "--plot bags/demo.png" in (ROOT / "Makefile").read_text()
    assert (ROOT / "bags" / "README.md").is_file()
