"""The shipped URDF (installed under share/nn_arm_control/urdf/) is the generator's output."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.urdf import URDF_FILE, stanford_arm_urdf

REPO = Path(__file__).resolve().parents[2]


def test_the_shipped_urdf_equals_the_generator_output():
    shipped = (REPO / URDF_FILE).read_text()
    assert shipped == stanford_arm_urdf(3)
    # ... which is what the simulator publishes on /robot_description and Pinocchio loads.
    assert shipped == StanfordArm(3).urdf


def test_check_flags_a_stale_file(tmp_path):
    stale = tmp_path / "stanford_arm.urdf"
    stale.write_text(stanford_arm_urdf(3).replace("stanford_arm", "other_arm"))
    cmd = [sys.executable, "-m", "stanford_arm_sim.urdf", "--out", str(stale)]
    assert subprocess.run([*cmd, "--check"], capture_output=True).returncode == 1
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert subprocess.run([*cmd, "--check"], capture_output=True).returncode == 0
    assert stale.read_text() == stanford_arm_urdf(3)
