"""The Dask side of :mod:`.sweep`: a loopback LocalCluster or an existing scheduler, one task per run.

Kept apart so that ``--serial`` and the studies that run sweeps serially never
import distributed.
"""
from __future__ import annotations

import importlib
import logging
import signal
import threading

import dask

from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin


class ImportModules(WorkerPlugin):
    """Imports modules on every worker, also on those a nanny restarts (plugins registering controller types)."""

    name = "arm-sweep-imports"

    def __init__(self, modules):
        self.modules = tuple(modules)

    def setup(self, worker):
        for module in self.modules:
            importlib.import_module(module)


def local_cluster(workers: int) -> LocalCluster:
    """``workers`` single-threaded worker processes (each with a nanny that restarts it if it
    dies), on 127.0.0.1 only, no dashboard."""
    # The scheduler serves HTTP (health, metrics) even without a dashboard; by default on port
    # 8787, taken by whichever cluster came first: any free port, on loopback too.
    # Without a dashboard nobody reads the workers' statistical profile, which samples the
    # running task's stack 100 times a second: off. The nannies keep this config for restarts.
    # Ctrl-C on a terminal goes to the whole process group: the workers would die of it half-way
    # through an import (tracebacks, "Nanny failed to start") while this process stores what
    # finished. Spawned with SIGINT ignored, which they inherit, they are stopped by the
    # cluster's teardown instead; a Ctrl-C during these few seconds of start-up is dropped.
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                silence_logs=logging.ERROR)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def run_on_dask(todo, execute, save_runs: bool, arrived, *, workers: int, scheduler: str | None = None,
                imports=(), lost, client=None) -> None:
    """Submit ``execute(run, save_runs)`` for every ``(key, run)`` of ``todo`` and call
    ``arrived(key, result)`` as each completes; a task that never returned (its worker died
    past Dask's retries, the cluster went away) arrives as ``lost(key, text)``. ``client``:
    an open Client to use (it stays open); else one on ``scheduler`` or on a new
    LocalCluster of ``workers``, both closed at the end."""
    if client is not None:
        _submit(client, todo, execute, save_runs, arrived, imports, lost)
        return
    cluster = None if scheduler else local_cluster(workers)
    try:
        try:
            own = Client(scheduler or cluster)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler}: "
                                  f"{' '.join(str(exc).split())}") from None
        with own:
            _submit(own, todo, execute, save_runs, arrived, imports, lost)
    finally:
        if cluster is not None:
            cluster.close()


def _submit(client, todo, execute, save_runs, arrived, imports, lost) -> None:
    if imports:
        client.register_plugin(ImportModules(imports))
    futures = {client.submit(execute, run, save_runs, key=f"arm-sweep-{k}", pure=False): k for k, run in todo}
    try:
        for future in as_completed(futures):
            k = futures[future]
            try:
                # A result lives on its worker until gathered: a worker that dies
                # in between loses it too (Dask recomputes it, or gives up).
                result = future.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, CancelledError, a lost connection
                result = lost(k, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
            arrived(k, result)
    finally:
        for future in futures:
            future.cancel()
