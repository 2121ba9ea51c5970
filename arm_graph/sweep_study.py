"""The sweep runner's second kind of run: a study function called with a configuration dict.

A study's reading grid (the Chapter 4 SISO examples, the Chapter 5 simplified system, a
training, the mapping study's settings) is a list of :class:`StudyRun`: the function, named
``package.module:function`` so that a worker imports it, and a JSON configuration. Its key is
the SHA-256 of that canonical configuration, as a closed-loop run's (:mod:`.sweep_spec`), so
:func:`run_studies` caches results in the same ``runs.jsonl`` (:class:`.sweep.ResultStore`),
resumes after a kill, and runs serially, on a LocalCluster of ``--workers N`` or on an existing
Dask scheduler (:mod:`.sweep_dask`) with the same numbers: each result is passed through JSON
(floats round-trip exactly) whether it comes from this process, a worker or the cache.
"""
from __future__ import annotations

import contextlib
import importlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .sweep import ERROR, LOST, ResultStore, RunResult
from .sweep_spec import _canonical, _digest

KIND = "study"


@dataclass(frozen=True)
class StudyRun:
    """``function(config)`` must return a JSON-able dict (its metrics) and depend on ``config`` alone."""

    function: str
    config: dict = field(default_factory=dict)

    def configuration(self) -> dict:
        return {"kind": KIND, "function": self.function, "config": self.config}

    def key(self) -> str:
        return _digest(self.configuration())

    def resolve(self):
        module, _, name = self.function.partition(":")
        if not module or not name:
            raise ValueError(f"a study function is named 'package.module:function', not {self.function!r}")
        return getattr(importlib.import_module(module), name)


def execute_study(run: StudyRun, save_run: bool = False) -> RunResult:
    """One study run; an exception is a row with status ``error`` (``save_run`` is ignored: no run CSV)."""
    start = time.perf_counter()
    key = run.key()
    try:
        result = run.resolve()(json.loads(_canonical(run.config)))
        if not isinstance(result, dict):
            raise TypeError(f"{run.function} returned {type(result).__name__}, not a dict")
        metrics = json.loads(json.dumps(result, allow_nan=True))
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, not the end of the grid
        return RunResult(key, ERROR, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                         wall_time=time.perf_counter() - start)
    return RunResult(key, "finished", "", metrics, time.perf_counter() - start)


def execute_studies(runs, _save_runs: bool = False) -> list[RunResult]:
    """:func:`execute_study` of each of ``runs``, in order: one Dask task's work."""
    return [execute_study(run) for run in runs]


def run_studies(runs, *, out: Path | None = None, workers: int | None = None, scheduler: str | None = None,
                serial: bool = False, client=None, imports=()) -> list[RunResult]:
    """Run ``runs`` (StudyRuns), each configuration once, and return their results in order.

    ``out``: a folder whose ``runs.jsonl`` caches results by key (runs found there are not run
    again; lost runs are not stored). ``serial``: in this process; else on ``client``, on
    ``scheduler`` or on a new LocalCluster of ``workers`` (default: one per core)."""
    keys = [r.key() for r in runs]
    by_key = dict(zip(keys, runs))
    results = ResultStore(out).load() if out is not None else {}
    todo = [(k, by_key[k]) for k in dict.fromkeys(keys) if k not in results or results[k].status == LOST]
    if todo:
        with ResultStore(out) if out is not None else contextlib.nullcontext() as store:
            def arrived(k, result):
                results[k] = result
                if store is not None and result.status != LOST:
                    store.add(result)

            if serial:
                for k, run in todo:
                    arrived(k, execute_study(run))
            else:
                from .sweep_dask import run_on_dask

                # A task per run: a study's run takes seconds, beside which a task's cost is nothing,
                # and single runs share the workers best.
                run_on_dask(todo, execute_studies, False, arrived, workers=workers or os.cpu_count() or 1,
                            scheduler=scheduler, imports=imports, lost=lambda k, text: RunResult(k, LOST, text),
                            client=client, group=lambda runs, threads: 1)
    return [results[k] for k in keys]


def metrics_or_raise(results: list[RunResult]) -> list[dict]:
    """The metrics of every result; the first that did not finish raises RuntimeError with its message."""
    for r in results:
        if r.status != "finished":
            raise RuntimeError(f"study run {r.key[:12]} {r.status}: {r.error}")
    return [r.metrics for r in results]
