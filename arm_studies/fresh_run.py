"""``--check`` of a study's page and figures: a fresh run compared byte for byte with the committed files."""
from __future__ import annotations

import sys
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
