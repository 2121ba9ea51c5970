"""The layering contract (`.importlinter`): every import points down the layers, the packages
that share a floor import nothing from each other, no module circle inside a package, no ROS
import in the cores; and the tests under test/<layer>/ keep the same order. Checked on the tree
as it is, and shown able to fail: a copy of the tree with one planted violation must break
exactly the contract it violates.
"""
from __future__ import annotations

import ast
import configparser
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def floors(config: Path) -> list[tuple[str, ...]]:
    """The layers contract of ``config``, top to bottom; a floor of independent packages is a tuple."""
    parser = configparser.ConfigParser()
    parser.read(config)
    lines = parser["importlinter:contract:layers"]["layers"].split("\n")
    return [tuple(p.strip() for p in line.split("|")) for line in lines if line.strip()]


FLOORS = floors(ROOT / ".importlinter")
LAYERS = tuple(p for floor in FLOORS for p in floor)


def below(pkg: str) -> set[str]:
    """The packages ``pkg`` may import: those on the floors under its own."""
    i = next(i for i, floor in enumerate(FLOORS) if pkg in floor)
    return {p for floor in FLOORS[i + 1:] for p in floor}


def lint(tree: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT), "--no-cache", "--no-logo"], cwd=tree, capture_output=True, text=True,
                          env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}, timeout=120)


def test_the_contract_has_control_and_decision_as_siblings_above_the_wire_and_the_networks():
    assert FLOORS == [("arm_studies",), ("arm_graph",), ("arm_runtime",), ("nn_controllers", "rule_supervisor"),
                      ("stanford_arm_sim",), ("arm_interfaces", "arm_networks")]


def test_the_tree_keeps_every_contract():
    result = lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "3 kept, 0 broken" in result.stdout, result.stdout


def package_dependencies() -> dict[str, set[str]]:
    """Package -> the project packages it imports (any import, inside functions too)."""
    graph = grimp.build_graph(*LAYERS)
    out = {}
    for pkg in LAYERS:
        imported = set()
        for module in graph.find_descendants(pkg) | {pkg}:
            imported |= {m.split(".")[0] for m in graph.find_modules_directly_imported_by(module)}
        out[pkg] = imported - {pkg}
    return out


def test_every_package_imports_only_packages_below_it():
    deps = package_dependencies()
    print("\n".join(f"{pkg} -> {', '.join(sorted(deps[pkg])) or '-'}" for pkg in LAYERS))
    for pkg in LAYERS:
        assert deps[pkg] <= below(pkg), f"{pkg} imports {sorted(deps[pkg] - below(pkg))}"
    assert deps["arm_interfaces"] == deps["arm_networks"] == set()


# -- the tests keep the layers too ----------------------------------------------------------
# test/<folder>/ tests the package of that layer. A test imports its own package and those
# below it; tests of a law or a supervisor may also run it in the closed loop through the
# runtime layer (as ros2_control tests controllers under a controller_manager). Tests that
# need the graph (nodes with bags, the launcher) live in test/graph/. The shared harness at
# test/ (ros_harness.py: domains, node processes) is not a layer's test.
TEST_FOLDERS = {
    "interfaces": "arm_interfaces",
    "networks": "arm_networks",
    "plant": "stanford_arm_sim",
    "control": "nn_controllers",
    "decision": "rule_supervisor",
    "runtime": "arm_runtime",
    "graph": "arm_graph",
    "studies": "arm_studies",
}
HARNESS = {"control": {"arm_runtime"}, "decision": {"arm_runtime"}}


def imported_packages(path: Path) -> set[str]:
    """The project packages a file imports, at any depth (inside functions too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found & set(LAYERS)


def violations_in_tests(test_root: Path) -> list[str]:
    out = []
    for folder in sorted(p for p in test_root.iterdir() if p.is_dir() and p.name != "__pycache__"):
        assert folder.name in TEST_FOLDERS, f"test/{folder.name}/ is no layer's folder: add it to TEST_FOLDERS"
        pkg = TEST_FOLDERS[folder.name]
        allowed = {pkg} | below(pkg) | HARNESS.get(folder.name, set())
        for path in sorted(folder.rglob("*.py")):
            for imported in sorted(imported_packages(path) - allowed):
                out.append(f"{path.relative_to(test_root.parent)} imports {imported}")
    return out


def test_every_test_imports_only_its_layer_and_below():
    assert violations_in_tests(ROOT / "test") == []


@pytest.mark.slow
def test_a_lower_layer_test_importing_a_higher_package_is_caught(tmp_path):
    tests = tmp_path / "test"
    shutil.copytree(ROOT / "test", tests, ignore=shutil.ignore_patterns("__pycache__"))
    assert violations_in_tests(tests) == []
    for folder, statement in [("plant", "import nn_controllers.pid"), ("control", "from rule_supervisor import rules"),
                              ("decision", "import nn_controllers.registry"), ("networks", "import stanford_arm_sim"),
                              ("runtime", "from arm_graph import launcher"), ("control", "import arm_studies.composite")]:
        path = tests / folder / "test_planted.py"
        path.write_text(f"def test_planted():\n    {statement}  # noqa\n")
        assert violations_in_tests(tests) == [f"test/{folder}/test_planted.py imports {statement.split()[1].split('.')[0]}"]
        path.unlink()


# -- each contract can fail -----------------------------------------------------------------
PLANTS = {
    # name -> (the contract it breaks, file, code appended: an import inside a function, which counts too)
    "plant -> control": ("Every import points down the layers", "stanford_arm_sim/dh.py", "import nn_controllers.rls"),
    "control -> decision": ("Every import points down the layers", "nn_controllers/pid.py",
                            "import rule_supervisor.rules"),
    "decision -> control": ("Every import points down the layers", "rule_supervisor/rules.py",
                            "from nn_controllers import mrac"),
    "control -> runtime": ("Every import points down the layers", "nn_controllers/mrac.py",
                           "from arm_runtime import engine"),
    "decision -> runtime": ("Every import points down the layers", "rule_supervisor/classifier.py",
                            "import arm_runtime.train_classifier"),
    "networks -> plant": ("Every import points down the layers", "arm_networks/mlp.py", "import stanford_arm_sim.dh"),
    "networks -> wire": ("Every import points down the layers", "arm_networks/training.py",
                         "import arm_interfaces.param_file"),
    "wire -> networks": ("Every import points down the layers", "arm_interfaces/generated_file.py",
                         "import arm_networks.mlp"),
    "runtime -> graph": ("Every import points down the layers", "arm_runtime/engine.py", "import arm_graph.run_io"),
    "circle in control": ("No import circle", "nn_controllers/pid.py", "from nn_controllers import registry"),
    "circle in runtime": ("No import circle", "arm_runtime/engine.py", "from arm_runtime import train_vsc"),
    "ROS in control": ("cores import no ROS", "nn_controllers/rls.py", "import rclpy"),
    "ROS in networks": ("cores import no ROS", "arm_networks/dynamical.py", "import rclpy"),
    "ROS in runtime": ("cores import no ROS", "arm_runtime/thresholds.py", "from std_msgs.msg import Header"),
}


@pytest.fixture(scope="module")
def tree_copy(tmp_path_factory):
    def copy(name: str) -> Path:
        tree = tmp_path_factory.mktemp(name.replace(" ", "_").replace(">", ""))
        shutil.copy(ROOT / ".importlinter", tree)
        for pkg in LAYERS:
            shutil.copytree(ROOT / pkg, tree / pkg, ignore=shutil.ignore_patterns("__pycache__"))
        return tree
    return copy


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_a_planted_violation_breaks_its_contract(tree_copy, plant):
    contract, file, statement = PLANTS[plant]
    tree = tree_copy(plant)
    with (tree / file).open("a") as f:
        f.write(f"\n\ndef _planted_violation():\n    {statement}  # noqa\n")
    result = lint(tree)
    assert result.returncode != 0, result.stdout
    assert "2 kept, 1 broken" in result.stdout, result.stdout
    broken = result.stdout.split("Broken contracts", 1)[1]
    assert contract in broken, result.stdout
