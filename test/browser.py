"""Debian's headless Chromium for the tests of the HTML pages: offline, WebGL on SwiftShader."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path


def chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    # Fails, never skips: `make test` installs Debian's chromium when it is missing (as root, as CI runs).
    assert found, "no chromium on PATH: apt-get install -y chromium (make test does it as root)"
    return found


def browse(page: Path, *what: str, tmp_path: Path) -> subprocess.CompletedProcess:
    """Headless Chromium on ``page``, offline (every host name resolves to nothing), after 20 s of
    virtual time for the scripts; WebGL on SwiftShader, as on a machine without a GPU."""
    args = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader", "--hide-scrollbars", "--host-resolver-rules=MAP * ~NOTFOUND",
            "--window-size=1280,1400", "--virtual-time-budget=20000", f"--user-data-dir={tmp_path / 'profile'}",
            *what, page.as_uri()]
    r = subprocess.run(args, capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    return r
