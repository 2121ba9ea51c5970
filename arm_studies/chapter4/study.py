"""The Chapter 4 examples (Sec. 4.3-4.4, Examples 4.1-4.5, Figs. 4.3-4.16) as one command.

::

    python -m arm_studies.chapter4 --out docs/chapter4 --report docs/chapter4_report.md

identifies and controls the single-input plants of Examples 4.1-4.5 with the dynamical network
(:mod:`arm_networks.dynamical`) and the static MLP of Chapter 3 with back-propagation, both inside the
identification model (4.13) and the control law (4.20) (:mod:`arm_networks.identification`), and writes
into ``--out`` the figures and ``metrics.json`` (every curve, run and probe), and with ``--report`` the
page. The runs (:mod:`.runs`, :mod:`.probes`, every setting from :mod:`.readings`) go through the sweep
runner's study runs (:mod:`arm_graph.sweep_study`): serially (``--workers 1``, the default) or on a
LocalCluster of ``--workers N``, with the same files either way. Every verdict is computed from the
metrics by the claims of :mod:`.claims`, fixed before the runs; ``--check`` compares a fresh run with
the committed files byte for byte.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from arm_graph.sweep_study import metrics_or_raise, run_studies
from arm_studies.common.check import check_fresh
from arm_studies.common.templates import render
from arm_studies.jsonable import finite

from . import grid as G
from . import probes as P
from . import runs as R
from .claims import evaluate_claims
from .figures import write_figures
from .readings import LEDGER
from .report import COMMAND, PROG, evidence, report_markdown

TRACES = ("t", "y_d", "y_ref", "y", "u")   # per-sample signals of the tracking runs: in the figures only


def without_traces(obj):
    """``obj`` without the per-sample signals of the tracking runs (metrics.json keeps the numbers)."""
    if isinstance(obj, dict):
        is_run = "rms" in obj
        return {k: without_traces(v) for k, v in obj.items() if not (is_run and k in TRACES)}
    if isinstance(obj, list):
        return [without_traces(v) for v in obj]
    return obj


def notes(ledger=LEDGER) -> dict:
    """The page's readings of the scan and definitions, as the lists metrics.json keeps."""
    here = Path(__file__).resolve().parent
    items = [line[2:] for line in (here / "scan_readings.md").read_text().splitlines() if line.startswith("- ")]
    defs = render(__file__, "definitions.md.j2", L=ledger.value)
    return {"readings": items, "definitions": [line[2:] for line in defs.splitlines() if line.startswith("- ")]}


def _run(work: dict, workers: int, cache: Path | None) -> dict:
    names = list(work)
    results = metrics_or_raise(run_studies([work[n] for n in names], serial=workers == 1, workers=workers, out=cache))
    return dict(zip(names, results))


def compute(scale: float = 1.0, probes: bool = True, workers: int = 1, cache: Path | None = None,
            ledger=LEDGER) -> dict:
    """All examples (``scale`` < 1 shortens every pass count: tests) and, with ``probes``, the probes."""
    npasses = R.passes(scale, ledger)
    work = {f"main {k}": r for k, r in R.plan(npasses, probes, ledger).items()}
    if probes:
        work.update({f"probe {k}": r for k, r in P.plan(npasses, ledger).items()})
    work.update({f"grid {k}": r for k, r in G.plan(npasses, scale, ledger).items()})
    done = _run(work, workers, cache)
    main = {k[5:]: v for k, v in done.items() if k.startswith("main ")}
    gains = ledger.value("gains_41")
    result = {"example_41": [main[f"41_43 gain {g:g}"]["example_41"] for g in gains],
              "example_42": main["42_45"]["example_42"],
              "example_43": [x for g in gains for x in main[f"41_43 gain {g:g}"]["example_43"]],
              "example_44": main["44"], "example_45": main["42_45"]["example_45"]}
    result["probes"] = P.assemble({k[6:]: v for k, v in done.items() if k.startswith("probe ")}, main,
                                  ledger) if probes else {}
    result["claims"] = evaluate_claims(result, ledger)
    result["readings"] = G.assemble({k[5:]: v for k, v in done.items() if k.startswith("grid ")}, result, ledger)
    shortened = ([f"pass counts x {scale:g}"] if scale != 1.0 else []) + ([] if probes else ["no probes"])
    result["inputs"] = {"command": COMMAND, "shortened": "; ".join(shortened), "passes": npasses, **notes(ledger)}
    return {k: result[k] for k in ("inputs", "claims", "readings", "example_41", "example_42", "example_43", "example_44",
                                   "example_45", "probes")}


def write(result: dict, out: Path, report: Path | None, rel: str | None = None) -> list[str]:
    """The figures, metrics.json and (``report``) the page."""
    figures = write_figures(result, out)
    (out / "metrics.json").write_text(json.dumps(finite(without_traces(result)), indent=1, allow_nan=False) + "\n")
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(report_markdown(result, out, report, rel=rel))
    return figures


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The Chapter 4 examples (4.1-4.5): curves, runs, figures, "
                                "metrics and the report page with computed verdicts.")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the figures and metrics.json")
    p.add_argument("--report", type=Path, metavar="FILE", help="write the report page here")
    p.add_argument("--scale", type=float, default=1.0, metavar="X",
                   help="multiply every pass count by X (0 < X <= 1; tests)")
    p.add_argument("--no-probes", action="store_true", help="skip the probe runs")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="worker processes of a Dask LocalCluster (default 1: serial, no Dask); same files")
    p.add_argument("--cache", type=Path, default=None, help="folder keeping the runs' results (runs.jsonl)")
    p.add_argument("--check", action="store_true",
                   help="write nothing: regenerate and compare with the files in --out and --report "
                        "(exit 1 if any differs)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if not (math.isfinite(args.scale) and 0 < args.scale <= 1):
        print(f"{PROG}: error: --scale must be in (0, 1], got {args.scale!r}", file=sys.stderr)
        return 2
    if args.workers < 1:
        print(f"{PROG}: error: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    if args.out.exists() and not args.out.is_dir():
        print(f"{PROG}: error: --out {args.out} exists and is not a folder", file=sys.stderr)
        return 2
    result = compute(args.scale, probes=not args.no_probes, workers=args.workers, cache=args.cache)
    if args.check:
        return check_fresh(PROG, lambda folder, page, rel: write(result, folder, page, rel), args.out, args.report,
                           args.quiet)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    write(result, args.out, args.report)
    if not args.quiet:
        for c in result["claims"]:
            print(f"({c['claim']}) {c['verdict']}: {evidence(c)}")
        print(f"{PROG}: done in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0
