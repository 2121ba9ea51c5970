"""End to end: ``colcon build`` of this package in a fresh ROS 2 workspace, as a ROS user would do it.

A copy of the repository is built with colcon (the PyPI packages pinned in requirements.txt,
driven by this interpreter, so the installed executables run on it), once as a plain install
and once with ``--symlink-install``. The tests then source ``install/setup.sh`` and check
what ``ros2 run nn_arm_control <executable>`` relies on: the ament index marker, the
executables in ``lib/nn_arm_control/``, ``share/nn_arm_control/package.xml``, the Python
packages and their bundled YAML importable from the install, and ``arm_launch --list``
running from there.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow   # builds the package with colcon (`make test-fast` leaves it out)

PACKAGE = "nn_arm_control"
REPO = Path(__file__).resolve().parents[2]
# Every console script of setup.py must be an executable `ros2 run` finds.
EXECUTABLES = tuple(re.findall(r'"(\w+) = [\w.]+:main"', (Path(__file__).resolve().parents[2] / "setup.py").read_text()))
# Folders of the repository that are not part of the package source (local state, outputs).
TOP_LEVEL_SKIP = {".git", ".venv", "bags", "build", "install", "log", "out"}
ANYWHERE_SKIP = {"__pycache__", ".pytest_cache"}
TIMEOUT = 240

# `colcon` itself, run on this interpreter (the `colcon` console script may be on no PATH).
COLCON = [sys.executable, "-c", "import sys; from colcon_core.command import main; sys.exit(main())"]


def _ignore(folder: str, names: list[str]) -> set[str]:
    skip = {n for n in names if n in ANYWHERE_SKIP or n.endswith(".egg-info")}
    if Path(folder).resolve() == REPO:
        skip |= TOP_LEVEL_SKIP & set(names)
    return skip


def source_packages() -> list[str]:
    """The top-level Python packages of the source tree (folders at the root with an ``__init__.py``)."""
    return sorted(p.parent.name for p in REPO.glob("*/__init__.py"))


def source_modules() -> list[str]:
    """Dotted names of every module and subpackage under the source packages."""
    names = []
    for pkg in source_packages():
        for path in (REPO / pkg).rglob("*.py"):
            rel = path.relative_to(REPO).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            if not ANYWHERE_SKIP & set(parts):
                names.append(".".join(parts))
    return sorted(names)


def bundled_yaml(folder: str) -> list[str]:
    return sorted(p.name for p in (REPO / folder).glob("*.yaml"))


def run(cmd, *, env, cwd, timeout=TIMEOUT) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout)


class Workspace:
    def __init__(self, root: Path, symlink: bool, env: dict):
        self.root = root
        self.symlink = symlink
        self.env = env                               # the environment after sourcing install/setup.sh
        self.prefix = root / "install" / PACKAGE
        self.build = root / "build" / PACKAGE

    def python(self, code: str) -> subprocess.CompletedProcess:
        return run([sys.executable, "-c", code], env=self.env, cwd=self.root)


@pytest.fixture(scope="module", params=[False, True], ids=["install", "symlink-install"])
def ws(request, tmp_path_factory) -> Workspace:
    symlink = request.param
    root = tmp_path_factory.mktemp("symlink_ws" if symlink else "ws")
    src = root / "src" / PACKAGE
    shutil.copytree(REPO, src, ignore=_ignore, symlinks=True)
    (root / "colcon_home").mkdir()

    try:
        import colcon_core  # noqa: F401
        import colcon_ros  # noqa: F401
    except ImportError as exc:
        pytest.fail(f"colcon is not installed in {sys.prefix} ({exc}); `make venv` installs requirements.txt")

    env = dict(os.environ)
    env["COLCON_HOME"] = str(root / "colcon_home")    # no user defaults.yaml / mixins
    env.pop("COLCON_PREFIX_PATH", None)
    build = run([*COLCON, "build", *(["--symlink-install"] if symlink else [])], env=env, cwd=root)
    assert build.returncode == 0, f"colcon build failed:\n{build.stdout}\n{build.stderr}"
    assert f"Finished <<< {PACKAGE}" in build.stdout, build.stdout

    # What a user's shell has after `. install/setup.sh` (colcon's POSIX script needs no /opt/ros).
    dump = "import json, os; print(json.dumps(dict(os.environ)))"
    sourced = run(["sh", "-c", f'. "{root}/install/setup.sh" && exec "{sys.executable}" -c "{dump}"'],
                  env=env, cwd=root)
    assert sourced.returncode == 0, sourced.stderr
    return Workspace(root, symlink, json.loads(sourced.stdout))


def test_colcon_identifies_an_ament_python_package(ws):
    listed = run([*COLCON, "list"], env=ws.env, cwd=ws.root)
    assert listed.returncode == 0, listed.stderr
    assert listed.stdout.split() == [PACKAGE, f"src/{PACKAGE}", "(ros.ament_python)"]


def test_installed_layout(ws):
    marker = ws.prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE
    assert marker.is_file()
    package_xml = ws.prefix / "share" / PACKAGE / "package.xml"
    assert package_xml.is_file()
    assert f"<name>{PACKAGE}</name>" in package_xml.read_text()
    assert sorted(p.name for p in (ws.prefix / "share" / PACKAGE / "scenarios").glob("*.yaml")) \
        == bundled_yaml("stanford_arm_sim/scenarios")
    assert sorted(p.name for p in (ws.prefix / "share" / PACKAGE / "config").glob("*.yaml")) \
        == bundled_yaml("nn_controllers/config")
    # The ros2 launch file, where `ros2 launch nn_arm_control arm.launch.py` looks for it.
    launch_file = ws.prefix / "share" / PACKAGE / "launch" / "arm.launch.py"
    assert launch_file.is_file() and launch_file.read_text() == (REPO / "launch" / "arm.launch.py").read_text()
    # The URDF and the Foxglove layout, byte for byte the repository's.
    for rel in ("urdf/stanford_arm.urdf", "foxglove/nn_arm_control.json", "plotjuggler/nn_arm_control.xml"):
        installed = ws.prefix / "share" / PACKAGE / rel
        assert installed.is_file() and installed.read_bytes() == (REPO / rel).read_bytes(), installed
    assert sorted(p.name for p in (ws.prefix / "share" / PACKAGE / "urdf").iterdir()) == ["stanford_arm.urdf"]
    assert sorted(p.name for p in (ws.prefix / "share" / PACKAGE / "foxglove").iterdir()) == ["nn_arm_control.json"]

    lib = ws.prefix / "lib" / PACKAGE
    assert sorted(p.name for p in lib.iterdir()) == sorted(EXECUTABLES)
    for exe in EXECUTABLES:
        path = lib / exe
        assert path.is_file() and os.access(path, os.X_OK), path
        assert path.read_text().splitlines()[0] == f"#!{sys.executable}", "must run on this interpreter"
    assert not (ws.prefix / "bin").exists(), "console scripts must go to lib/nn_arm_control, not bin/"

    site = list(ws.prefix.glob("lib/python*/site-packages"))
    assert len(site) == 1, site
    assert str(site[0]) in ws.env["PYTHONPATH"].split(os.pathsep)
    assert str(ws.prefix) in ws.env["AMENT_PREFIX_PATH"].split(os.pathsep)


def test_python_packages_and_yaml_import_from_the_install(ws):
    probe = f"""
import importlib.util, json, pkgutil
from importlib import resources
from importlib.metadata import distribution
out = {{"modules": {{}}, "data": {{}}, "entry_points": {{}}}}
for top in {source_packages()!r}:
    pkg = __import__(top)
    out["modules"][top] = pkg.__file__
    for info in pkgutil.walk_packages(pkg.__path__, top + "."):
        out["modules"][info.name] = importlib.util.find_spec(info.name).origin
for pkg, folder in (("stanford_arm_sim", "scenarios"), ("nn_controllers", "config")):
    out["data"][folder] = sorted(str(p) for p in (resources.files(pkg) / folder).iterdir()
                                 if p.name.endswith(".yaml"))
dist = distribution("{PACKAGE}")
out["dist"] = str(dist.locate_file(""))
for ep in dist.entry_points:
    if ep.group == "console_scripts":
        fn = ep.load()
        out["entry_points"][ep.name] = fn.__module__ + ":" + fn.__name__
print(json.dumps(out))
"""
    r = ws.python(probe)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)

    # Symlink installs import the sources through the build folder's links; plain installs a copy.
    home = ws.build if ws.symlink else ws.prefix
    assert sorted(out["modules"]) == source_modules(), "a module of the source tree is not installed"
    for name, origin in out["modules"].items():
        assert Path(origin).is_relative_to(home), f"{name} imported from {origin}, not from {home}"
    assert Path(out["dist"]).is_relative_to(home), out["dist"]

    for folder, source in (("scenarios", "stanford_arm_sim/scenarios"), ("config", "nn_controllers/config")):
        paths = [Path(p) for p in out["data"][folder]]
        assert [p.name for p in paths] == bundled_yaml(source)
        assert all(p.is_relative_to(home) and p.is_file() for p in paths), paths

    assert sorted(out["entry_points"]) == sorted(EXECUTABLES)
    assert all(target.endswith(":main") for target in out["entry_points"].values()), out["entry_points"]


def test_ros2_run_finds_the_executables_and_they_run(ws):
    # `ros2 run PKG EXE` runs <get_package_prefix(PKG)>/lib/PKG/EXE.
    r = ws.python(f"from ament_index_python.packages import get_package_prefix; "
                  f"print(get_package_prefix('{PACKAGE}'))")
    assert r.returncode == 0, r.stderr
    prefix = Path(r.stdout.strip())
    assert prefix == ws.prefix
    lib = prefix / "lib" / PACKAGE

    listed = run([str(lib / "arm_launch"), "--list"], env=ws.env, cwd=ws.root)
    assert listed.returncode == 0, listed.stderr
    names = [line.split()[0] for line in listed.stdout.strip().splitlines()]
    assert names == sorted(Path(n).stem for n in bundled_yaml("stanford_arm_sim/scenarios"))

    helped = run([str(lib / "arm_experiment"), "--help"], env=ws.env, cwd=ws.root)
    assert helped.returncode == 0, helped.stderr
    assert helped.stdout.startswith("usage: arm_experiment")
