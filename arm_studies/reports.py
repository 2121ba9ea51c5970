"""Every study page at once: ``make reports`` regenerates them, ``make reports-check`` compares a fresh
run with the committed files.

    python -m arm_studies.reports [--check] [--only STUDY ...] [--docs DIR]

Each study runs as its own command (:data:`STUDIES`), in turn. ``--check`` runs them into a
temporary folder laid out as ``docs/`` (so the pages link their figures by the same relative
paths) and compares every file a study writes, byte for byte, with the committed one. The one
part of a page that is not reproducible, the composite page's decision times (wall times of
the machine), is left out of its comparison (:data:`WALL_TIME`).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from arm_studies.common.check import report_check

PROG = "arm_studies.reports"
# name -> (module, its figures folder under docs/, its page under docs/ or None: the folder holds it)
STUDIES = {
    "mapping": ("arm_studies.mapping", "mapping", None),
    "chapter4_arm": ("arm_studies.chapter4_arm", "chapter4_arm", "chapter4_arm_report.md"),
    "chapter4": ("arm_studies.chapter4", "chapter4", "chapter4_report.md"),
    "chapter5": ("arm_studies.chapter5", "chapter5", "chapter5_report.md"),
    "composite": ("arm_studies.composite", "composite", "composite_report.md"),
    "chapter3": ("arm_studies.chapter3", "chapter3", "chapter3_report.md"),
}
# The composite page's decision-time paragraph and section: wall times, different on every run.
WALL_TIME = {"composite_report.md": re.compile(
    r"^Decision time per sample \(wall time.*?$|^## Decision time per sample \(wall time.*?(?=^## )",
    re.M | re.S)}


def command(name: str, docs: Path) -> list[str]:
    module, folder, page = STUDIES[name]
    cmd = [sys.executable, "-m", module, "--out", str(docs / folder)]
    return cmd + (["--report", str(docs / page)] if page else [])


def outputs(name: str, docs: Path) -> list[Path]:
    """The files a study wrote under ``docs``, relative to it."""
    _, folder, page = STUDIES[name]
    found = sorted(p.relative_to(docs) for p in (docs / folder).rglob("*") if p.is_file())
    return found + ([Path(page)] if page else [])


def comparable(path: Path) -> bytes:
    data = path.read_bytes()
    mask = WALL_TIME.get(path.name)
    return mask.sub("", data.decode()).encode() if mask else data


def regenerate(names, docs: Path, quiet: bool) -> int:
    for name in names:
        start = time.perf_counter()
        done = subprocess.run(command(name, docs), stdout=subprocess.DEVNULL)
        if not quiet:
            print(f"{PROG}: {name}: exit {done.returncode} in {time.perf_counter() - start:.0f} s", file=sys.stderr)
        if done.returncode not in (0, 1):
            return done.returncode
    return 0


def check(names, docs: Path, quiet: bool) -> int:
    differ, checked = [], 0
    with tempfile.TemporaryDirectory(prefix="arm_reports_") as tmp:
        fresh = Path(tmp) / "docs"
        fresh.mkdir()
        for name in names:
            if regenerate([name], fresh, quiet) != 0:
                differ.append(f"{name}: the study failed")
                continue
            for rel in outputs(name, fresh):
                checked += 1
                committed = docs / rel
                if not committed.is_file() or comparable(committed) != comparable(fresh / rel):
                    differ.append(str(committed))
    return report_check(PROG, differ, checked, quiet)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="write nothing: compare a fresh run with the committed files")
    p.add_argument("--only", nargs="+", choices=list(STUDIES), default=list(STUDIES), metavar="STUDY",
                   help=f"the studies to run (default: all, {', '.join(STUDIES)})")
    p.add_argument("--docs", type=Path, default=Path("docs"), help="the committed pages' folder (default docs)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    return (check if args.check else regenerate)(args.only, args.docs, args.quiet)


if __name__ == "__main__":
    raise SystemExit(main())
