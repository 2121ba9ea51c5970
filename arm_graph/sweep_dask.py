"""The Dask side of :mod:`.sweep`: a loopback LocalCluster or an existing scheduler, a task per few runs.

Kept apart so that ``--serial`` and the studies that run sweeps serially never
import distributed.
"""
from __future__ import annotations

import hashlib
import importlib
import logging
import signal
import sys
import threading
import time
import weakref

import dask

from distributed import Client, LocalCluster, as_completed
from distributed.comm.core import CommClosedError
from distributed.core import Status
from distributed.diagnostics.plugin import WorkerPlugin


class ImportModules(WorkerPlugin):
    """Imports modules on every worker, also on those a nanny restarts (plugins registering controller types)."""

    name = "arm-sweep-imports"

    def __init__(self, modules):
        self.modules = tuple(modules)

    def setup(self, worker):
        for module in self.modules:
            importlib.import_module(module)


class ClosingHeartbeat(logging.Filter):
    """Drops the one record a worker logs, with a traceback, when its own close ends a heartbeat
    that was on its way: ``Worker.close`` sets the worker closing and stops the heartbeat's timer
    but not a call in flight, then closes its connection pool under it, and the call fails with a
    ``CommClosedError``: "ConnectionPool closing" if it was still connecting, "Stream is closed" if
    it was waiting for the answer (``distributed.worker.Worker.heartbeat``, ``except OSError:
    logger.exception``; distributed 2026.11). The error's text cannot tell the second from a
    scheduler that went away under a running worker, so the worker's own state decides: the record
    is dropped only while every worker :meth:`watch` was given in this process is closing or
    closed. A heartbeat of a running worker that fails for any reason is kept."""

    def __init__(self):
        super().__init__()
        self._workers: list[weakref.ref] = []

    def watch(self, worker) -> None:
        self._workers = [r for r in self._workers if r() is not None] + [weakref.ref(worker)]

    def _closing(self) -> bool:
        workers = [w for w in (r() for r in self._workers) if w is not None]
        return bool(workers) and all(w.status in _CLOSING for w in workers)

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not (isinstance(exc, CommClosedError)
                    and record.getMessage().startswith("Failed to communicate with scheduler during heartbeat")
                    and self._closing())


# Set by Worker.close before it stops anything (Status.closing_gracefully, a retirement, is not:
# the worker still runs then, and a failed heartbeat means something).
_CLOSING = (Status.closing, Status.closed)


class QuietClose(WorkerPlugin):
    """Puts :class:`ClosingHeartbeat` on every worker's log, on those a nanny restarts too."""

    name = "arm-sweep-quiet-close"

    def setup(self, worker):
        log = logging.getLogger("distributed.worker")
        quiet = next((f for f in log.filters if isinstance(f, ClosingHeartbeat)), None)
        if quiet is None:
            quiet = ClosingHeartbeat()
            log.addFilter(quiet)
        quiet.watch(worker)


def _stderr(line: str) -> None:
    print(f"arm_sweep: {line}", file=sys.stderr, flush=True)


# A LocalCluster without a dashboard: no statistical profile, and its processes' periodic checks
# slowed (`python -m arm_graph.sweep_bench` times a cluster of Dask's intervals against this one).
NO_PROFILE = {"distributed.worker.profile.enabled": False}
QUIET_CLUSTER = {
    **NO_PROFILE,
    "distributed.admin.tick.interval": "1s",                # event-loop health check (default 20 ms)
    "distributed.admin.system-monitor.interval": "5s",      # CPU, memory and network samples (500 ms)
    "distributed.worker.memory.monitor-interval": "1s",     # the nanny's and worker's memory checks (100 ms)
}


def local_cluster(workers: int, dashboard: str | None = None, config: dict = QUIET_CLUSTER) -> LocalCluster:
    """``workers`` single-threaded worker processes (each with a nanny that restarts it if it
    dies), on 127.0.0.1 only; no dashboard unless ``dashboard`` names its address
    (``127.0.0.1:8787``; it needs bokeh, pinned). ``config``: the Dask settings of a cluster without
    a dashboard (:data:`NO_PROFILE` keeps Dask's intervals, for the bench)."""
    # QuietClose on every worker from its start, not only once a sweep registers it: a cluster closed
    # before or without any run (a refused spec, the dashboard test) closes its workers too.
    if dashboard:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=dashboard, silence_logs=logging.ERROR, plugins={QuietClose()})
    # The scheduler serves HTTP (health, metrics) even without a dashboard; by default on port
    # 8787, taken by whichever cluster came first: any free port, on loopback too.
    # Without a dashboard nobody reads the workers' statistical profile, which samples the
    # running task's stack 100 times a second: off; nor the system monitor's plots. The rest of
    # QUIET_CLUSTER slows checks that wake every process's event loop many times a second, on
    # cores the runs need (docs/decisions.md). The nannies keep this config for restarts.
    # Ctrl-C on a terminal goes to the whole process group: the workers would die of it half-way
    # through an import (tracebacks, "Nanny failed to start") while this process stores what
    # finished. Spawned with SIGINT ignored, which they inherit, they are stopped by the
    # cluster's teardown instead; a Ctrl-C during these few seconds of start-up is dropped.
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set(config):
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                silence_logs=logging.ERROR, plugins={QuietClose()})
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def worker_threads(client) -> int:
    """The threads of the workers the scheduler of ``client`` has now (at least 1: a cluster
    still waiting for its workers is planned for one)."""
    return max(1, sum(client.nthreads().values()))


def warn_if_no_workers(client, where: str, say=_stderr) -> bool:
    """Say so when the scheduler of ``client`` has no worker (the runs would wait for one in
    silence); True if it has none."""
    if client.scheduler_info().get("workers"):
        return False
    address = client.scheduler.address
    say(f"warning: the Dask scheduler {where} has no workers; the runs wait until one connects "
        f"(start one with: dask worker {address})")
    return True


def run_on_dask(todo, execute, save_runs: bool, arrived, *, workers: int, scheduler: str | None = None,
                imports=(), lost, client=None, dashboard: str | None = None, say=_stderr, group) -> None:
    """Submit ``execute(runs, save_runs)`` for the ``(key, run)`` pairs of ``todo``, in tasks of
    ``group(len(todo), threads)`` consecutive runs each (``threads``: the workers' threads: ``workers``
    on a LocalCluster of its own, else those the scheduler has at the start), and call
    ``arrived(key, result)`` for each run of a task as the task completes (``execute`` returns the
    results of its runs in order); every run of a task that never returned (its worker died
    past Dask's retries, the cluster went away) arrives as ``lost(key, text)``. ``client``:
    an open Client to use (it stays open); else one on ``scheduler`` or on a new
    LocalCluster of ``workers``, both closed at the end. ``dashboard``: the LocalCluster's
    dashboard address (None: none); its link is said, as is a scheduler without workers."""
    if client is not None:
        warn_if_no_workers(client, f"of the client at {client.scheduler.address}", say)
        _submit(client, todo, execute, save_runs, arrived, imports, lost, group(len(todo), worker_threads(client)))
        return
    cluster = None if scheduler else local_cluster(workers, dashboard)
    try:
        try:
            own = Client(scheduler or cluster)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler}: "
                                  f"{' '.join(str(exc).split())}") from None
        with own:
            if dashboard or scheduler:
                link = own.dashboard_link if dashboard else None
                if link:
                    say(f"dashboard: {link}")
            if scheduler:
                warn_if_no_workers(own, f"at {scheduler}", say)
            # A LocalCluster of ours has ``workers`` single-threaded workers, registered or not yet.
            threads = workers if cluster is not None else worker_threads(own)
            _submit(own, todo, execute, save_runs, arrived, imports, lost, group(len(todo), threads))
    finally:
        if cluster is not None:
            close_cluster(cluster)


def close_cluster(cluster: LocalCluster, timeout: float = 10.0) -> None:
    """The workers first, then the scheduler (``LocalCluster.close`` alone closes the scheduler
    first, under workers that still send it heartbeats). A heartbeat already on its way when a
    worker closes still fails, inside the worker's own close: :class:`ClosingHeartbeat` keeps
    that one record out of the logs of every worker a sweep runs on."""
    try:
        cluster.scale(0)
        deadline = time.monotonic() + timeout
        while cluster.workers and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        cluster.close()


def task_key(keys) -> str:
    """A task's Dask key, from the keys of its runs: a scheduler that still holds a task of the
    same key hands back its result instead of running it, which is only right for the same runs."""
    if len(keys) == 1:
        return f"arm-sweep-{keys[0]}"
    return "arm-sweep-" + hashlib.sha256(" ".join(keys).encode()).hexdigest()[:16] + f"-{len(keys)}"


def _submit(client, todo, execute, save_runs, arrived, imports, lost, size) -> None:
    client.register_plugin(QuietClose())
    if imports:
        client.register_plugin(ImportModules(imports))
    futures = {}
    for i in range(0, len(todo), size):
        task = todo[i:i + size]
        keys = [k for k, _ in task]
        futures[client.submit(execute, [run for _, run in task], save_runs, key=task_key(keys), pure=False)] = keys
    try:
        for future in as_completed(futures):
            keys = futures[future]
            try:
                # A result lives on its worker until gathered: a worker that dies
                # in between loses it too (Dask recomputes it, or gives up).
                results = future.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, CancelledError, a lost connection
                text = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                results = [lost(k, text) for k in keys]
            for k, result in zip(keys, results, strict=True):
                arrived(k, result)
    finally:
        # One call for every future (each Future.cancel is a round trip to the scheduler of its own).
        client.cancel(list(futures))
