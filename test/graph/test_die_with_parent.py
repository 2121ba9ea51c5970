"""arm_graph.die_with_parent: a node started by arm_launch gets SIGTERM when the launcher dies,
set in the child itself (no Popen preexec_fn while the launcher's threads run)."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

LAUNCHER = Path(__file__).resolve().parents[2] / "arm_graph" / "launcher.py"


def _run(tmp_path, parent: int, *args: str) -> subprocess.CompletedProcess:
    (tmp_path / "probe_module.py").write_text(
        "import ctypes, sys\n"
        "sig = ctypes.c_int()\n"
        "ctypes.CDLL(None).prctl(2, ctypes.byref(sig))   # PR_GET_PDEATHSIG\n"
        "print(sig.value, sys.argv[1:])\n"
        "sys.exit(3)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))
    return subprocess.run([sys.executable, "-m", "arm_graph.die_with_parent", str(parent), "probe_module", *args],
                          capture_output=True, text=True, env=env, timeout=60)


def test_the_module_runs_with_its_arguments_and_the_parent_death_signal_set(tmp_path):
    r = _run(tmp_path, os.getpid(), "--ros-args", "-p", "x:=1")
    assert r.returncode == 3, r.stderr   # the module's own exit code
    assert r.stdout == "15 ['--ros-args', '-p', 'x:=1']\n"   # SIGTERM on the parent's death


def test_a_parent_that_died_before_the_signal_was_set_starts_no_node(tmp_path):
    r = _run(tmp_path, 1)   # not our parent: as if the launcher had died and the node been re-parented
    assert r.returncode == 143 and r.stdout == "", r.stdout + r.stderr


def test_the_launcher_starts_nodes_without_preexec_fn():
    calls = [n for n in ast.walk(ast.parse(LAUNCHER.read_text())) if isinstance(n, ast.Call)]
    assert not [c for c in calls if any(k.arg == "preexec_fn" for k in c.keywords)]
