"""arm_launch's console: a live progress line on a terminal only, per-sample events at DEBUG."""
from __future__ import annotations

import subprocess
import sys

import pytest

from ros_harness import fresh_domain, run_on_a_terminal

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)


def test_a_progress_line_on_a_terminal_and_the_summary_at_the_end():
    def launch():
        return [sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                "--scenario", "step", "--controller", "pid", "--duration", "1.0"]
    code, out = run_on_a_terminal(launch())
    assert code == 0, out
    assert "\rsample " in out and " of 100, " in out and " steps/s" in out
    # The line ends on the last sample, then the summary follows as before.
    assert out.index("sample 100 of 100") < out.index("scenario step: 100 steps, status finished")
    piped = subprocess.run(launch(), capture_output=True, text=True, timeout=240)
    assert piped.returncode == 0 and "\r" not in piped.stdout and " of 100, " not in piped.stdout


def test_per_sample_events_are_debug():
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                        "--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules",
                        "--duration", "0.6", "--drop-late-events"], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "new parameters in force" not in r.stdout
    relayed = [line for line in r.stdout.splitlines() if line.startswith("[")]
    # Start-up and end lines only: one or two per node, none per sample.
    assert len(relayed) <= 12, "\n".join(relayed)
