"""``python -m arm_graph.die_with_parent PPID MODULE ARGS...``: run MODULE as ``__main__`` (with
``ARGS`` as its command line) in a process that gets SIGTERM when the launcher (PPID) dies.

``arm_launch`` starts each node through this wrapper so that no node outlives it, even when
it is killed by SIGKILL. The die-with-parent signal is set here, in the child at start-up
(Linux ``prctl(PR_SET_PDEATHSIG)``), not by ``Popen(preexec_fn=...)``: that runs Python
between fork and exec while the launcher's relay threads are alive, which Python documents
as unsafe (it raised ``RuntimeError: release unlocked lock`` in ``subprocess._execute_child``
about once in seven launches). A launcher that died before the signal was set is no longer
this process's parent: then the node does not start at all. Elsewhere than Linux the
signal is not set.
"""
from __future__ import annotations

import os
import runpy
import signal
import sys

PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel for ``sig`` when this process's parent dies; False where there is no prctl."""
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, sig) == 0
    except (OSError, AttributeError):
        return False


def main(argv: list[str]) -> int:
    if len(argv) < 2 or not argv[0].isdigit():
        print("usage: python -m arm_graph.die_with_parent PPID MODULE [ARGS...]", file=sys.stderr)
        return 2
    parent, module = int(argv[0]), argv[1]
    if set_parent_death_signal() and os.getppid() != parent:
        return 128 + signal.SIGTERM   # the launcher died before the signal was set: as if it had come
    sys.argv = [module, *argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
