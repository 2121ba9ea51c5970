"""``make stress``: the DDS tests, N times over, with every core kept busy.

Starts CPU hogs (busy-looping Python processes, one per core by default),
runs ``pytest -m ros`` (the tests that start real nodes) N times, and prints
one row per test node id: passes and failures out of N. The hogs are killed at
the end whatever happens (normal end, exception, SIGINT/SIGTERM, and by the
kernel if this script itself is killed). Not part of ``make test``.

Environment (or the matching options):
  STRESS_N       repetitions (default 5)
  STRESS_ARGS    pytest arguments selecting the tests (default ``-m ros``),
                 e.g. ``STRESS_ARGS="test/graph/test_sim_node.py -m ros"``
  STRESS_HOGS    busy processes (default: the number of cores)
  STRESS_OUT     folder for each repetition's log and JUnit XML (default out/stress)

Exit code 0 when every test passed every repetition, else 1.
"""
from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOG = "while True:\n    pass\n"


def _die_with_parent() -> None:
    """In a hog: SIGKILL when this script dies, even by SIGKILL (Linux prctl)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def start_hogs(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", HOG], preexec_fn=_die_with_parent,
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(n)]


def stop_hogs(hogs: list[subprocess.Popen]) -> None:
    for h in hogs:
        if h.poll() is None:
            h.kill()
    for h in hogs:
        h.wait()


def run_pytest(cmd, log) -> int:
    """pytest's exit code. pytest runs in a process group of its own; if this script is stopped
    meanwhile, the group (pytest and the nodes its tests started) gets SIGINT, so nodes stop
    cleanly, then SIGKILL after 30 s, so nothing is left running."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        return proc.wait()
    except BaseException:
        _signal_group(proc, signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            pass
        _signal_group(proc, signal.SIGKILL)
        proc.wait()
        raise


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def node_id(case: ET.Element) -> str:
    """pytest's node id from a JUnit ``testcase`` (classname ``test.test_x`` or ``test.test_x.Class``)."""
    parts = case.get("classname", "").split(".")
    # The module path ends at the first part that is a file under the root.
    for i in range(len(parts), 0, -1):
        path = Path(*parts[:i]).with_suffix(".py")
        if (ROOT / path).is_file():
            return "::".join([path.as_posix(), *parts[i:], case.get("name", "")])
    return "::".join([*parts, case.get("name", "")])


def outcomes(junit: Path) -> dict[str, tuple[str, str]]:
    """node id -> (outcome, first line of the message): passed, failed, error or skipped."""
    out = {}
    for case in ET.parse(junit).getroot().iter("testcase"):
        outcome, message = "passed", ""
        for child in case:
            if child.tag in ("failure", "error", "skipped"):
                outcome = {"failure": "failed"}.get(child.tag, child.tag)
                message = (child.get("message") or child.text or "").strip().splitlines()[:1]
                message = message[0][:160] if message else ""
                break
        key = node_id(case)
        if key not in out or out[key][0] == "passed":    # one report per test, the worst kept
            out[key] = (outcome, message)
    return out


def table(results: dict[str, list[str]], n: int) -> str:
    """One row per node id: passed, failed (failure or error), skipped, out of n repetitions."""
    width = max([len("test")] + [len(k) for k in results])
    lines = [f"| {'test':<{width}} | passed | failed | skipped | of |",
             f"|{'-' * (width + 2)}|--------|--------|---------|----|"]
    for key in sorted(results):
        got = results[key]
        passed, skipped = got.count("passed"), got.count("skipped")
        failed = len(got) - passed - skipped
        lines.append(f"| {key:<{width}} | {passed:>6} | {failed:>6} | {skipped:>7} | {n:>2} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=int(os.environ.get("STRESS_N", "5")), help="repetitions")
    ap.add_argument("--pytest-args", default=os.environ.get("STRESS_ARGS", "-m ros"),
                    help="pytest arguments selecting the tests")
    ap.add_argument("--hogs", type=int, default=int(os.environ.get("STRESS_HOGS", str(os.cpu_count() or 2))))
    ap.add_argument("--out", type=Path, default=Path(os.environ.get("STRESS_OUT", ROOT / "out" / "stress")))
    a = ap.parse_args(argv)
    if a.n < 1 or a.hogs < 0:
        ap.error("-n must be at least 1 and --hogs at least 0")
    a.out.mkdir(parents=True, exist_ok=True)

    def _terminate(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGHUP, _terminate)
    results: dict[str, list[str]] = defaultdict(list)
    failures: list[str] = []
    hogs = start_hogs(a.hogs)
    started = time.monotonic()
    try:
        print(f"stress: {a.hogs} CPU hog(s), {a.n} repetition(s) of pytest {a.pytest_args}", flush=True)
        for rep in range(1, a.n + 1):
            junit, log = a.out / f"rep{rep}.xml", a.out / f"rep{rep}.log"
            junit.unlink(missing_ok=True)
            cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", "-rA",
                   f"--junitxml={junit}", *shlex.split(a.pytest_args)]
            t0 = time.monotonic()
            with open(log, "w") as f:
                code = run_pytest(cmd, f)
            if not junit.is_file():
                raise SystemExit(f"stress: repetition {rep}: pytest exited {code} without a report; see {log}")
            got = outcomes(junit)
            if not got:
                raise SystemExit(f"stress: repetition {rep}: no test selected by {a.pytest_args!r}; see {log}")
            for key, (outcome, message) in got.items():
                results[key].append(outcome)
                if outcome != "passed":
                    failures.append(f"rep {rep}: {outcome} {key}: {message}")
            bad = sum(o != "passed" for o, _ in got.values())
            print(f"stress: repetition {rep}/{a.n}: {len(got) - bad} passed, {bad} not passed "
                  f"in {time.monotonic() - t0:.0f} s (pytest exit {code}; log {log})", flush=True)
    finally:
        stop_hogs(hogs)
    print(f"\nstress: {a.n} repetition(s) with {a.hogs} CPU hog(s) in {time.monotonic() - started:.0f} s\n")
    print(table(results, a.n))
    if failures:
        print("\nnot passed:")
        print("\n".join(failures))
    every = all(len(v) == a.n and all(o == "passed" for o in v) for v in results.values())
    return 0 if every else 1


if __name__ == "__main__":
    sys.exit(main())
