"""The layering contract (`.importlinter`): every import points down the layers, no module
circle inside a package, no ROS import in the cores. Checked on the tree as it is, and shown
able to fail: a copy of the tree with one planted violation per contract must break exactly it.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
# Top to bottom, as in .importlinter.
LAYERS = ("arm_studies", "arm_graph", "rule_supervisor", "nn_controllers", "stanford_arm_sim", "arm_interfaces")
LINT = Path(sys.executable).with_name("lint-imports")


def lint(tree: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT), "--no-cache", "--no-logo"], cwd=tree, capture_output=True, text=True,
                          env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}, timeout=120)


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
    for i, pkg in enumerate(LAYERS):
        assert deps[pkg] <= set(LAYERS[i + 1:]), f"{pkg} imports {sorted(deps[pkg] - set(LAYERS[i + 1:]))}"
    assert deps["arm_interfaces"] == set()


PLANTS = {
    # contract name -> (file, code appended: an import inside a function, which counts too)
    "Every import points down the layers": ("stanford_arm_sim/dh.py", "import nn_controllers.rls"),
    "No import circle": ("nn_controllers/pid.py", "from nn_controllers import registry"),
    "cores import no ROS": ("nn_controllers/rls.py", "import rclpy"),
}


@pytest.fixture(scope="module")
def tree_copy(tmp_path_factory):
    def copy(name: str) -> Path:
        tree = tmp_path_factory.mktemp(name.replace(" ", "_"))
        shutil.copy(ROOT / ".importlinter", tree)
        for pkg in LAYERS:
            shutil.copytree(ROOT / pkg, tree / pkg, ignore=shutil.ignore_patterns("__pycache__"))
        return tree
    return copy


@pytest.mark.parametrize("contract", sorted(PLANTS))
def test_a_planted_violation_breaks_its_contract(tree_copy, contract):
    tree = tree_copy(contract)
    file, statement = PLANTS[contract]
    with (tree / file).open("a") as f:
        f.write(f"\n\ndef _planted_violation():\n    {statement}  # noqa\n")
    result = lint(tree)
    assert result.returncode != 0, result.stdout
    assert "2 kept, 1 broken" in result.stdout, result.stdout
    broken = result.stdout.split("Broken contracts", 1)[1]
    assert contract in broken, result.stdout
