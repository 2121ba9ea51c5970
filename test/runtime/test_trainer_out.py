"""Every trainer refuses an --out it could not write, before training (issue 19): one line, exit 2."""
from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["arm_runtime.train_dnn", "arm_runtime.train_classifier",
                                    "arm_runtime.thresholds", "arm_runtime.train_vsc"])
@pytest.mark.parametrize("where", ["folder", "under a file"])
def test_an_out_that_is_a_folder_or_under_a_file_is_one_line(tmp_path, module, where):
    out = tmp_path if where == "folder" else tmp_path / "plain" / "w.json"
    (tmp_path / "plain").write_text("a file")
    r = subprocess.run([sys.executable, "-m", module, "--out", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "error: --out" in lines[0] and str(out) in lines[0], r.stderr
    assert (tmp_path / "plain").read_text() == "a file"
