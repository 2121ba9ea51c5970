"""Process lifetime of the graph's nodes: init, spin, clean stop, exit code.

rclpy's default handlers shut the context down on SIGINT, after which a node
can no longer flush its last messages. Here SIGINT, SIGTERM and SIGHUP only
set a flag; the spin loop then returns, every node gets :meth:`finish` (the
controllers wait for their last commands to be acknowledged, the recorder
drains and closes its bag) and the context is shut down in ``finally``. A
normal stop prints no traceback.

A node that ends the run by itself (the simulator) sets ``exit_code`` to an
int; the loop stops once every such node in the process has done so. A node
that cannot go on (the recorder on a full disk) makes what it owns safe and
sets ``failure`` to a one-line reason: the loop stops, the other nodes finish,
the reason is printed as ``error: ...`` and the exit code is 1 (no exception
leaves a callback, so the executor prints no stack).
"""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future


class StopFlag:
    """Set by a signal; wakes the spin loop within one poll period."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.event = threading.Event()
        self.signal_name = ""   # the first signal's name ("SIGTERM"); "" while none came
        self._previous: dict = {}

    def install(self) -> None:
        self._previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}

    def restore(self) -> None:
        """The handlers from before :meth:`install` (a composed launcher goes on after the run)."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def _handle(self, signum, frame) -> None:
        if not self.event.is_set():
            self.signal_name = signal.Signals(signum).name
        self.event.set()

    def __bool__(self) -> bool:
        return self.event.is_set()


def make_executor():
    """rclpy's C++ EventsExecutor where there is one, else the SingleThreadedExecutor.

    The EventsExecutor dispatches each message without rebuilding a wait set
    in Python (the SingleThreadedExecutor's cost per ``spin_once`` grows with
    every publisher, subscription, service and QoS event of the process's
    nodes). ``ARM_EXECUTOR=single`` forces the SingleThreadedExecutor.
    """
    if os.environ.get("ARM_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def spin_nodes(nodes, stop: StopFlag, poll: float = 0.02) -> None:
    """Spin ``nodes`` on one executor until stopped or every self-ending node has ended.

    The executor dispatches in its own loop for ``poll`` seconds at a time (a future that never
    completes), and the nodes are looked at in between: a ``spin_once`` per event made these
    Python checks, and the call around them, part of every message (about 5 us of CPU of the
    16 us a publish and take cost in one process, on the EventsExecutor)."""
    executor = make_executor()
    for n in nodes:
        executor.add_node(n)
    enders = [n for n in nodes if hasattr(n, "exit_code")]
    try:
        while not stop and rclpy.ok():
            if enders and all(n.exit_code is not None for n in enders):
                break
            if any(getattr(n, "failure", "") for n in nodes):
                break
            # A new future each time: the executor registers a wake-up callback on the one it is given.
            executor.spin_until_future_complete(Future(), timeout_sec=poll)
    except ExternalShutdownException:
        pass
    finally:
        for n in nodes:
            executor.remove_node(n)
        executor.shutdown(timeout_sec=0)


def run(make_nodes, args=None, stop: StopFlag | None = None) -> int:
    """Entry point body: build the nodes with ``make_nodes()``, spin, finish, return the exit code.

    ``stop``: the caller's flag, to learn afterwards which signal (if any) stopped the nodes
    (the composed launcher reports it); its handlers are restored on return.
    """
    # A node that will not stop can be asked where it is: `kill -USR1 PID` prints every
    # thread's Python stack (the launcher does so before it kills a node that ignored SIGINT).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    own_flag = stop is None
    stop = StopFlag() if own_flag else stop
    stop.install()
    nodes = []
    code = 0
    try:
        nodes = make_nodes()
        # What is built by now (modules, the model, the nodes) lives as long as the process: out of
        # the collector's sight, its full collections no longer walk it every few thousand samples.
        gc.freeze()
        spin_nodes(nodes, stop)
        failures = [n.failure for n in nodes if getattr(n, "failure", "")]
        for n in nodes:
            finish = getattr(n, "finish", None)
            if finish is not None and not getattr(n, "failure", ""):
                finish()
        codes = [n.exit_code for n in nodes if getattr(n, "exit_code", None) is not None]
        code = max(codes) if codes else 0
        for failure in failures:
            print(f"error: {failure}", file=sys.stderr, flush=True)
            code = max(code, 1)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except (StartupError, ParameterException) as exc:
        # Bad parameters at start-up: one line, exit code 2, like a bad command line.
        print(f"error: {exc}", file=sys.stderr)
        code = 2

    finally:
        # A node process whose nodes have finished must not hang in rclpy's teardown: destroy_node
        # intermittently never returns from destroying the type description service after a signal
        # (seen twice in two-worker test suites; docs/decisions.md). Its work is done by
        # then (finish() has flushed its last messages), so it exits with its code after
        # DESTROY_TIMEOUT_S, saying so. Not in a composed launcher, which goes on after its nodes.
        guard = None
        if own_flag:
            failing = sys.exc_info()[0] is not None
            guard = threading.Timer(DESTROY_TIMEOUT_S, _exit_stuck, (1 if failing else code,))
            guard.daemon = True
            guard.start()
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        if guard is not None:
            guard.cancel()
        if not own_flag:
            stop.restore()   # a node process keeps its flag to the end: a late signal changes nothing
    return code


# Seconds a node process gives rclpy's teardown (destroy_node, shutdown) before it exits anyway:
# well inside the launcher's STOP_TIMEOUT_S with finish()'s 2 s of acknowledgements before it.
DESTROY_TIMEOUT_S = 3.0


def _exit_stuck(code: int) -> None:
    print(f"warning: rclpy's teardown (destroy_node) did not return within {DESTROY_TIMEOUT_S:g} s, after the "
          f"node had finished; exiting with code {code}", file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(code)


class StartupError(Exception):
    """A node cannot start with the parameters it was given (the message says which)."""

