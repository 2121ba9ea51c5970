"""``python -m arm_graph.bench_profile``: where a running lockstep graph spends its time (py-spy, bench-only).

Runs the graph as users run it (``arm_launch --mode lockstep --scenario composite
--controller mrac2 --supervisor rules --bag ...``, separate processes, the run
lengthened with ``--duration`` so that it outlasts the profile), and samples
``arm_sim``, one controller process and the bag recorder with ``py-spy record
--format raw --nonblocking`` for ``--seconds``, beginning ``--wait`` seconds after the
simulator has started the run (its "starting the run" line: on a slow machine the
nodes' start-up, the reference's parsing above all, outlasts any fixed wait, and
would be profiled as if it were the running graph). py-spy counts only
active samples (not a thread waiting in the executor's ``wait``), so the
shares are of each process's busy time. Prints, per process, the top functions
by self time (the leaf of the stack) and by total time (anywhere in the stack).
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, deque
from pathlib import Path

from arm_graph.bench import pick_domains, ros_env
from stanford_arm_sim.sim_node import RUN_STARTED

NODES = {"arm_sim": "stanford_arm_sim.sim_node", "controller": "nn_controllers.controller_node",
         "bag_recorder": "arm_graph.recorder_node"}
_LINE = re.compile(r":\d+\)$")


class RunWatch:
    """Reads a launcher's relayed output in a thread, so that its pipe never fills, and notes when the
    simulator has started the run; keeps the last lines for an error."""

    def __init__(self, stream):
        self.started = threading.Event()
        self._news = threading.Event()     # the run started, or the output ended
        self.ended = False
        self.tail: deque[str] = deque(maxlen=100)
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.tail.append(line)
            if RUN_STARTED in line:
                self.started.set()
                self._news.set()
        self.ended = True
        self._news.set()

    def wait_started(self, timeout: float) -> None:
        """Return once the run has started; raise if the output ends first or ``timeout`` s pass."""
        self._news.wait(timeout)
        if not self.started.is_set():
            why = "its output ended before its run started" if self.ended else \
                f"it did not start its run within {timeout:g} s"
            raise RuntimeError(f"the graph failed: {why}; its last output:\n" + "".join(self.tail)[-3000:])

    def output(self) -> str:
        """Everything kept of the output, once it has ended (or after 5 s)."""
        self._thread.join(timeout=5)
        return "".join(self.tail)


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _cmdline(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
    except OSError:
        return []


def find_nodes(launcher_pid: int, timeout: float = 60.0) -> dict[str, int]:
    """label -> pid of each of :data:`NODES` among the launcher's children (the first controller)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = {}
        for pid in sorted(_children(launcher_pid)):
            for label, module in NODES.items():
                if module in _cmdline(pid) and label not in found:
                    found[label] = pid
        if len(found) == len(NODES):
            return found
        time.sleep(0.2)
    raise RuntimeError(f"the graph's nodes did not start within {timeout} s")


def parse_raw(text: str) -> tuple[int, Counter, Counter]:
    """(samples, self counts, total counts) of py-spy's raw (collapsed) output, per function
    ``name (file)`` with the line numbers dropped."""
    self_c, total_c, samples = Counter(), Counter(), 0
    for line in text.splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        n = int(count)
        frames = [_LINE.sub(")", f) for f in stack.split(";")]
        frames = [f for f in frames if not f.startswith("process ") and not f.startswith("thread ")]
        if not frames:
            continue
        samples += n
        self_c[frames[-1]] += n
        for f in set(frames):
            total_c[f] += n
    return samples, self_c, total_c


def profile(seconds: float = 10.0, wait: float = 1.0, rate: int = 250, duration: float = 60.0,
            domain_id: int | None = None, start_timeout: float = 120.0) -> dict:
    """Profile ``arm_sim``, one controller and the recorder of a running graph (see the module docstring)."""
    py_spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(py_spy).exists():
        raise RuntimeError("py-spy is not installed: pip install -r requirements-bench.txt")
    if domain_id is None:
        domain_id = pick_domains(1)[0]
    env = ros_env(domain_id)
    out = {}
    with tempfile.TemporaryDirectory(prefix="arm_profile_") as tmp:
        cmd = [sys.executable, "-m", "arm_graph.launcher", "--mode", "lockstep", "--scenario", "composite",
               "--controller", "mrac2", "--supervisor", "rules", "--bag", str(Path(tmp) / "bag"),
               "--duration", str(duration), "--drop-late-events", "--isolated", "--domain-id", str(domain_id),
               "--metrics-out", str(Path(tmp) / "metrics.json")]
        graph = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        watch = RunWatch(graph.stdout)
        try:
            pids = find_nodes(graph.pid)
            watch.wait_started(start_timeout)
            time.sleep(wait)
            spies = {label: subprocess.Popen([py_spy, "record", "--pid", str(pid), "--duration", str(int(seconds)),
                                              "--rate", str(rate), "--format", "raw", "--nonblocking",
                                              "--output", str(Path(tmp) / f"{label}.txt")],
                                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                     for label, pid in pids.items()}
            for label, spy in spies.items():
                log, _ = spy.communicate(timeout=seconds + 60)
                raw = Path(tmp) / f"{label}.txt"
                if spy.returncode != 0 or not raw.exists():
                    raise RuntimeError(f"py-spy could not profile {label} (exit {spy.returncode}): {log[-1000:]}")
                samples, self_c, total_c = parse_raw(raw.read_text())
                out[label] = {"pid": pids[label], "samples": samples, "rate": rate, "seconds": seconds,
                              "self": self_c.most_common(), "total": total_c.most_common()}
        finally:
            if graph.poll() is None:
                graph.terminate()
            try:
                graph.wait(timeout=60)
            except subprocess.TimeoutExpired:
                graph.kill()
                graph.wait()
            watch.output()   # the reader's end, with the launcher's
    return out


def markdown(prof: dict, top: int = 12) -> str:
    out = []
    for label, p in prof.items():
        n = max(1, p["samples"])
        busy = p["samples"] / (p["rate"] * p["seconds"])
        out += [f"{label} (pid {p['pid']}): {p['samples']} active samples at {p['rate']} Hz over {p['seconds']:g} s "
                f"(busy about {busy:.0%} of the time)", "",
                "| function (file) | self | total |", "| --- | --- | --- |"]
        total = dict(p["total"])
        self_ = dict(p["self"])
        names = [f for f, _ in p["self"][:top]]
        # The callers with the most time below them, leaving out the frames every sample passes through.
        names += [f for f, c in p["total"] if f not in names and c < p["samples"]][:top // 2]
        for f in names:
            out.append(f"| `{f}` | {self_.get(f, 0) / n:.1%} | {total.get(f, 0) / n:.1%} |")
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_profile", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="how long py-spy samples each process")
    ap.add_argument("--wait", type=float, default=1.0, help="seconds after the run has started before sampling")
    ap.add_argument("--rate", type=int, default=250, help="py-spy samples per second")
    ap.add_argument("--top", type=int, default=12, help="rows per process")
    ap.add_argument("--domain-id", type=int, default=None, help="default: drawn from 215..232")
    args = ap.parse_args(argv)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    if not (args.seconds >= 1 and args.wait >= 0 and args.rate > 0 and args.top > 0):
        ap.error("--seconds must be at least 1, --wait at least 0, --rate and --top positive")
    try:
        prof = profile(args.seconds, args.wait, args.rate, duration=max(60.0, 4 * (args.seconds + args.wait)),
                       domain_id=args.domain_id)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(markdown(prof, args.top))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
