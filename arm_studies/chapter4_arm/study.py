"""The arm of Chapter 4 (Sec. 4.5, Tables 4.1-4.2, Fig. 4.19) as one command.

::

    python -m arm_studies.chapter4_arm --out docs/chapter4_arm --report docs/chapter4_arm_report.md

runs the decentralized ``dnn`` controller with the bundled trained networks (``arm_train_dnn``)
and, on the same runs, the static-network baseline, MRAC controls 1 and 2 and computed torque
(:mod:`.runs`), and writes ``metrics.json``, the figures and (``--report``) the page. Output is
deterministic (no wall times are written); ``--check`` compares a fresh run with the files.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from arm_studies.common.check import check_fresh

from .readings import LEDGER
from .report import report
from .runs import study

PROG = "arm_studies.chapter4_arm"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("docs/chapter4_arm"))
    p.add_argument("--report", type=Path, default=None)
    p.add_argument("--motions", nargs="*", default=list(LEDGER["motions"].value), help="Chapter 3 scenarios to "
                   f"run besides {LEDGER['main'].value} (default: all of %(default)s)")
    p.add_argument("--check", action="store_true", help="write nothing: regenerate in a temporary folder and "
                   "compare byte for byte with the files in --out and --report (exit 1 if any differs)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    if args.check:
        def produce(folder, page, rel):
            doc = study(folder, progress=False, motions=args.motions)
            if page is not None:
                report(doc, folder, page, rel)
        return check_fresh(PROG, produce, args.out, args.report, args.quiet)
    doc = study(args.out, progress=not args.quiet, motions=args.motions)
    if args.report is not None:
        report(doc, args.out, args.report)
    print(f"verdict: {doc['verdict']['verdict']}", file=sys.stderr)
    return 0
