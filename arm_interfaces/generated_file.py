"""``--check`` of a bundled file that a command generates (trained weights, data sets), or its writing.

The trainers (``arm_train_dnn``, ``arm_train_classifier``) regenerate their JSON
file deterministically; ``--check`` compares the regenerated text with the
committed file byte for byte and, when they differ, names the top-level keys
that differ and the command that regenerates the file.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from . import kernels


def out_problem(path: Path) -> str | None:
    """Why a trainer could not write its file at ``path`` (a folder, a folder that is a file,
    not writable), or None: asked before the training, which takes minutes, not after it."""
    path = Path(path)
    if path.is_dir():
        return f"--out {path}: is a folder; give the file to write"
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        return f"--out {path}: {parent} is a file, not a folder"
    if parent is not None and not os.access(parent, os.W_OK | os.X_OK):
        return f"--out {path}: {parent} is not writable"
    return None


def check_regenerated(prog: str, path: Path, text: str, command: str, elapsed: float, quiet: bool = False) -> int:
    """0 if ``path`` holds ``text`` exactly; else 1, with one line on stderr saying why."""
    if not path.is_file():
        print(f"{prog}: {path} does not exist", file=sys.stderr)
        return 1
    old = path.read_text()
    if old != text:
        try:
            a, b = json.loads(old), json.loads(text)
            keys = [k for k in dict.fromkeys(list(a) + list(b)) if a.get(k) != b.get(k)]
        except json.JSONDecodeError:
            keys = ["(the file is not JSON)"]
        print(f"{prog}: {path} differs from what `{command}` generates (in: {', '.join(keys)}); "
              "regenerate it with that command" + ("" if kernels.pinned() else f"; {kernels.HINT}"), file=sys.stderr)
        return 1
    if not quiet:
        print(f"{prog}: {path} is reproduced byte for byte by `{command}` ({elapsed:.1f} s)")
    return 0


def write_or_check(prog: str, path: Path, text: str, command: str, elapsed: float, check: bool,
                   quiet: bool = False) -> int:
    """The end of a trainer: ``--check`` (:func:`check_regenerated`), or write ``text`` to ``path``."""
    if check:
        return check_regenerated(prog, path, text, command, elapsed, quiet)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        print(f"{prog}: error: cannot write {path}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if not quiet:
        print(f"{prog}: wrote {path} in {elapsed:.1f} s", file=sys.stderr)
    return 0
