"""``--check`` of a study: a fresh run in a temporary folder compared byte for byte with the committed files."""
from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from arm_interfaces import kernels


def differs(committed: Path, fresh: bytes | str) -> bool:
    """True unless ``committed`` exists and holds exactly ``fresh`` (bytes, or text)."""
    if not committed.is_file():
        return True
    return (committed.read_bytes() if isinstance(fresh, bytes) else committed.read_text()) != fresh


def report_check(prog: str, differ: list[str], checked: int, quiet: bool = False) -> int:
    """Exit code of a check of ``checked`` files of which ``differ`` differ: one line each on stderr."""
    for path in differ:
        print(f"{prog}: differs from a fresh run: {path}", file=sys.stderr)
    if differ and not kernels.pinned():
        print(f"{prog}: {kernels.HINT}", file=sys.stderr)
    if not differ and not quiet:
        print(f"{prog}: {checked} files identical to a fresh run")
    return 1 if differ else 0


def check_fresh(prog: str, produce: Callable[[Path, Path | None, str | None], None], out: Path,
                report: Path | None = None, quiet: bool = False) -> int:
    """Run ``produce(folder, page, rel)`` into a temporary folder (``page``: where to write the report, or
    None; ``rel``: the figures' folder as the committed page links it) and compare every file it writes
    with the one of the same name in ``out``, and the page with ``report``. Returns the exit code."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / "out"
        fresh.mkdir()
        page = None if report is None else Path(tmp) / "report.md"
        rel = None if report is None else os.path.relpath(out, report.parent)
        produce(fresh, page, rel)
        names = sorted(p.name for p in fresh.iterdir())
        differ = [str(out / n) for n in names if differs(out / n, (fresh / n).read_bytes())]
        if report is not None and differs(report, page.read_bytes()):
            differ.append(str(report))
    return report_check(prog, differ, len(names) + (report is not None), quiet)
