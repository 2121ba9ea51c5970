"""RLS against back-propagation on two nonlinear mappings (Sec. 3.5.3, Figs. 3.15-3.16).

    python -m arm_studies.mapping --out docs/mapping

The runs (:mod:`.runs`) go through the sweep runner's study runs
(:mod:`arm_graph.sweep_study`): serially (``--workers 1``) or on a LocalCluster of
``--workers N``, with the same files either way; ``--cache DIR`` keeps
their results (``runs.jsonl``) for a rerun.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from arm_graph.sweep_study import metrics_or_raise, run_studies
from arm_studies.jsonable import finite

from . import figures, report, runs
from .readings import LEDGER


def run(out: Path, ledger=LEDGER, jobs: int | None = None, quiet: bool = False, cache: Path | None = None) -> dict:
    """Run the comparison under ``ledger``, write the plots, the summary and the pages into ``out``;
    returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    work = runs.plan(ledger)
    workers = jobs or min(len(work), os.cpu_count() or 1)
    results = metrics_or_raise(run_studies(work, serial=workers == 1, workers=workers, out=cache))
    summary = runs.summarise(work, results, ledger)
    for t, entry in summary["tasks"].items():
        figures.plot_task(out / f"mapping_{t}.png", entry, ledger.value("nets"), summary["epochs"])
    table = report.table(summary, ledger)
    (out / "summary.json").write_text(json.dumps(finite(summary), indent=1, allow_nan=False) + "\n")
    (out / "table.md").write_text(table)
    (out / "README.md").write_text(report.readme(summary, table, ledger))
    if not quiet:
        print(table)
        print(f"wrote {out}/: mapping_*.png, summary.json, table.md, README.md "
              f"({time.perf_counter() - t0:.0f} s, {workers} worker process{'es' if workers > 1 else ''})")
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m arm_studies.mapping", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="output directory (docs/mapping for the committed copy)")
    for name, text in (("samples", "training inputs per task"), ("epochs", "passes over the training set"),
                       ("inits", "initialisations per net"),
                       ("seed", "seed of data, initial weights and sample order")):
        p.add_argument(f"--{name}", type=int, default=None,
                       help=f"{text} (default: the ledger's, {LEDGER[name].value})")
    p.add_argument("--workers", "--jobs", dest="jobs", type=int, default=None,
                   help="worker processes of a Dask LocalCluster (default: CPU count; 1: serial, no Dask)")
    p.add_argument("--cache", type=Path, default=None, help="folder keeping the runs' results (runs.jsonl)")
    args = p.parse_args(argv)
    changed = {n: getattr(args, n) for n in ("samples", "epochs", "inits", "seed") if getattr(args, n) is not None}
    run(args.out, LEDGER.replaced(**changed), args.jobs, cache=args.cache)
    return 0
