"""Probe: how long an external ``ros2 param set`` on a controller takes during a loaded supervised run.

Starts CPU hogs (as ``make stress``), then ``arm_launch --isolated --scenario
composite --controller mrac2 --supervisor classifier --mode MODE``, and while
the run goes on sets a parameter of one controller over and over through its
``set_parameters`` service, as a user in a second shell would. Not a test: a
tool whose numbers the decisions log quotes.

``--client fresh`` models ``ros2 param set`` itself: every call is a new node
(a new DDS participant, so discovery each time), waits for the service, sends
ONE request and waits for the answer (ros2param waits without a bound; here
``--cap`` s, after which the call counts as lost). ``--client persistent``
keeps one client and times request -> answer only, so what it measures is how
long the controller takes to serve the request.

The default parameter set is ``apply_at_sample = -1`` (validated, changes no
law); ``--param variant=2`` etc. sets a law parameter. Prints each call's
times and a summary: calls, lost, p50/p99/max of the answer latency and of the
whole call, and the supervisor's own timeouts and refusals from the run's log.

    .venv/bin/python test/param_probe.py --mode realtime --hogs 2 --duration 40
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

import numpy as np  # noqa: E402

from stress import start_hogs, stop_hogs  # noqa: E402


def _param(name: str, text: str):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    value = int(text)
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value))


class Client:
    """SetParameters calls on one node's service from this process, on ``domain``."""

    def __init__(self, domain: int, service: str, fresh: bool, cap: float):
        self.domain, self.service, self.fresh, self.cap = domain, service, fresh, cap
        self._persistent = None if fresh else self._open()

    def _open(self):
        import rclpy
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor

        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=self.domain)
        node = rclpy.create_node(f"param_probe_{os.getpid()}_{time.monotonic_ns()}", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        return ctx, node, ex, node.create_client(SetParameters, self.service)

    @staticmethod
    def _close(handle):
        import rclpy

        ctx, node, ex, _ = handle
        ex.shutdown(timeout_sec=0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)

    def call(self, params) -> dict:
        """One call: {'ready': s until the service was ready, 'answer': s request -> answer
        (None if lost), 'total': s, 'result': reason or 'ok'}."""
        from rcl_interfaces.srv import SetParameters

        t0 = time.monotonic()
        handle = self._open() if self.fresh else self._persistent
        _, _, ex, client = handle
        try:
            deadline = t0 + self.cap
            while not client.service_is_ready():
                if time.monotonic() > deadline:
                    return {"ready": None, "answer": None, "total": time.monotonic() - t0, "result": "no service"}
                ex.spin_once(timeout_sec=0.01)
            t_ready = time.monotonic()
            future = client.call_async(SetParameters.Request(parameters=params))
            while not future.done():
                if time.monotonic() > t_ready + self.cap:
                    return {"ready": t_ready - t0, "answer": None, "total": time.monotonic() - t0,
                            "result": "lost"}
                ex.spin_once(timeout_sec=0.01)
            t_done = time.monotonic()
            r = future.result().results[0]
            return {"ready": t_ready - t0, "answer": t_done - t_ready, "total": t_done - t0,
                    "result": "ok" if r.successful else f"refused: {r.reason}"}
        finally:
            if self.fresh:
                self._close(handle)

    def close(self):
        if self._persistent is not None:
            self._close(self._persistent)


def _stats(values) -> dict:
    if not values:
        return {}
    a = np.asarray(values)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def main(argv=None) -> int:
    from arm_graph.launcher import claim_domain

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    ap.add_argument("--duration", type=float, default=40.0, help="run length (s of scenario time)")
    ap.add_argument("--hogs", type=int, default=os.cpu_count() or 1, help="busy processes (default: cores)")
    ap.add_argument("--client", choices=("fresh", "persistent"), default="fresh")
    ap.add_argument("--node", default="joint_2_controller", help="the controller whose parameter is set")
    ap.add_argument("--param", default="apply_at_sample=-1", help="NAME=INT to set (default apply_at_sample=-1)")
    ap.add_argument("--interval", type=float, default=0.1, help="pause between calls (s)")
    ap.add_argument("--workers", type=int, default=1,
                    help="clients calling at the same time, each in a thread of its own (more fresh calls per run)")
    ap.add_argument("--cap", type=float, default=30.0, help="a call not answered within this is lost (s)")
    ap.add_argument("--composed", action="store_true", help="the graph in one process")
    ap.add_argument("--json", default=None, help="also write the summary here")
    ap.add_argument("--log", default=None, help="write the launcher's output here")
    args = ap.parse_args(argv)
    name, _, value = args.param.partition("=")
    params = [_param(name, value)]

    domain = claim_domain()
    hogs = start_hogs(args.hogs)
    cmd = [sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(domain),
           "--scenario", "composite", "--controller", "mrac2", "--supervisor", "classifier",
           "--mode", args.mode, "--duration", str(args.duration)] + (["--composed"] if args.composed else [])
    lines: list[str] = []
    started = threading.Event()
    ended = []    # monotonic time of the simulator's "finished" line
    launcher = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def read():
        for line in launcher.stdout:
            lines.append(line)
            if "starting the run" in line:
                started.set()
            if "[arm_sim]" in line and ("finished" in line or "error" in line.lower()):
                ended.append(time.monotonic())

    threading.Thread(target=read, daemon=True).start()
    calls = []
    clients = []
    try:
        if not started.wait(120):
            print("the run did not start:\n" + "".join(lines[-30:]), file=sys.stderr)
            return 1
        t_run = time.monotonic()
        clients = [Client(domain, f"/{args.node}/set_parameters", args.client == "fresh", args.cap)
                   for _ in range(args.workers)]

        def work(client):
            while launcher.poll() is None and not ended:
                t = time.monotonic()
                r = client.call(params)
                r["start"] = t - t_run   # s since the run started
                calls.append(r)
                print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()}),
                      flush=True)
                time.sleep(args.interval)

        workers = [threading.Thread(target=work, args=(c,), daemon=True) for c in clients]
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        launcher.wait(120)
    finally:
        for c in clients:
            c.close()
        if launcher.poll() is None:
            launcher.terminate()
            launcher.wait(60)
        stop_hogs(hogs)
    # A call the end of the run cut short (its node stopping) is no measurement of the run.
    t_end = (ended[0] - t_run) if ended else float("inf")
    cut = [r for r in calls if r["answer"] is None and r["start"] + r["total"] >= t_end]
    calls = [r for r in calls if r not in cut]
    text = "".join(lines)
    if args.log:
        Path(args.log).write_text(text)
    summary = {
        "command": " ".join(["test/param_probe.py"] + (argv if argv is not None else sys.argv[1:])),
        "calls": len(calls),
        "cut_by_the_end": len(cut),
        "run_s": t_end,
        "lost": sum(r["answer"] is None for r in calls),
        "lost_at_s": [round(r["start"], 2) for r in calls if r["answer"] is None],
        "refused": sum(r["result"].startswith("refused") for r in calls),
        "answer_s": _stats([r["answer"] for r in calls if r["answer"] is not None]),
        "total_s": _stats([r["total"] for r in calls if r["answer"] is not None]),
        "supervisor_timeouts": text.count("did not answer within"),
        "supervisor_refusals": text.count("refused variant"),
        "responses_not_sent": text.count("failed to send response"),   # rmw: the client's reader unmatched
        "launcher_exit": launcher.returncode,
    }
    print(json.dumps(summary, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
