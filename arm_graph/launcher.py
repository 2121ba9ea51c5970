"""``arm_launch``: start the whole graph for one scenario, wait for it, stop it cleanly.

Every node is its own process (``--composed``: all of them in this process on
one executor). As any ROS 2 launcher, it runs them on the domain of the shell
it was started from (``ROS_DOMAIN_ID``, 0 when unset) with that shell's
discovery settings (``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``), so
``ros2 node list`` in a second shell of the same environment sees the graph.
``--isolated`` instead claims a domain no other launch or test on this machine
holds, with localhost-only discovery, so that parallel runs never hear each
other (the tests and the benchmark use it). Start order: recorder, controllers,
simulator; the simulator waits until all of them are matched, runs the
scenario and exits; then the controllers and last the recorder get SIGINT, so
the bag holds every message. If a node dies before the end, the rest are
stopped and the launcher exits non-zero naming it.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from arm_interfaces import topics


@dataclass
class NodeSpec:
    """A node to start: its ROS name, the module whose ``main`` runs it, its ROS arguments."""

    name: str
    module: str
    ros_args: list = field(default_factory=list)


def _p(name, value) -> list:
    if isinstance(value, bool):
        value = "true" if value else "false"
    return ["-p", f"{name}:={value}"]


def graph_nodes(args, metrics_file: str) -> list[NodeSpec]:
    """The recorder (if any), the controller nodes and the simulator, in start order."""
    from nn_controllers.registry import controller_type
    from nn_controllers.engine import controller_node_name
    from nn_controllers.param_file import default_params_file
    from stanford_arm_sim.dh import joint_names

    cls = controller_type(args.controller)
    names = joint_names(3)
    params_file = args.params_file or default_params_file(cls.params_file_name())
    common = _p("control_period", args.control_period)
    specs = []
    if args.bag:
        # What the run is, in metadata.yaml (custom_data), for arm_bag_report.
        run = {"scenario": args.scenario, "controller": args.controller, "supervisor": args.supervisor or "",
               "mode": args.mode, "control_period": repr(float(args.control_period))}
        specs.append(NodeSpec(topics.RECORDER_NODE, "arm_graph.recorder_node",
                              _p("output", os.path.abspath(args.bag)) + _p("overwrite", args.overwrite)
                              + _p("custom_data", json.dumps([f"{k}={v}" for k, v in run.items()]))))
    joints = [None] if cls.centralized else list(names)
    for joint in joints:
        node = controller_node_name(args.controller, joint)
        ros = ["-r", f"__node:={node}"] + _p("joint", joint or "all") + _p("controller", args.controller) + common
        if Path(params_file).exists():
            ros += ["--params-file", str(params_file)]
        specs.append(NodeSpec(node, "nn_controllers.controller_node", ros))
    n_ctrl = len(joints)
    supervised = args.supervisor is not None
    if supervised:
        specs.append(NodeSpec(topics.SUPERVISOR_NODE, "rule_supervisor.supervisor_node",
                              _p("mode", args.supervisor) + _p("lockstep", args.mode == "lockstep") + common))
    sim = (_p("scenario", args.scenario) + _p("mode", args.mode) + common
           + _p("duration", float(args.duration or 0.0))
           + _p("required_subscribers", n_ctrl + (1 if args.bag else 0) + int(supervised) + args.extra_subscribers)
           + _p("wait_for_supervisor", supervised)
           + _p("required_command_publishers", n_ctrl) + _p("metrics_file", metrics_file))
    specs.append(NodeSpec(topics.SIM_NODE, "stanford_arm_sim.sim_node", sim))
    return specs


_claimed: list = []  # lock files held open for the life of the process


def claim_domain(low: int = 1, high: int = 200) -> int:
    """A ROS_DOMAIN_ID no other process on this machine has claimed: an exclusive lock on
    ``<tmp>/nn_arm_control_domains/<id>.lock``, held until this process exits, so that
    concurrent launches and test runs never share a domain."""
    import fcntl

    folder = Path(tempfile.gettempdir()) / "nn_arm_control_domains"
    folder.mkdir(exist_ok=True)
    candidates = list(range(low, high + 1))
    random.SystemRandom().shuffle(candidates)
    for d in candidates:
        f = open(folder / f"{d}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _claimed.append(f)
        return d
    raise RuntimeError(f"every ROS_DOMAIN_ID in {low}..{high} is claimed by another process")


def isolated_env(domain_id: int | None) -> dict:
    """This process's environment on its own DDS domain, discovering only on localhost."""
    env = dict(os.environ)
    if domain_id is None:
        domain_id = claim_domain()
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # Static peers would reach beyond localhost; an isolated graph has none.
    env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def user_env(domain_id: int | None) -> dict:
    """This process's environment as the user set it up: ``ROS_DOMAIN_ID`` from ``domain_id``,
    else from the environment, else 0 (the ROS 2 default); discovery settings untouched."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else env_domain_id())
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def env_domain_id() -> int:
    """The environment's ``ROS_DOMAIN_ID`` (0 when unset or empty); ValueError if it is not one."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    if not text.isdigit() or not 0 <= int(text) <= 232:
        raise ValueError(f"ROS_DOMAIN_ID={text!r} in the environment is not a domain id in 0..232")
    return int(text)


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the launcher dies, even by SIGKILL (Linux prctl), so no
    node outlives it; elsewhere a no-op."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Running:
    """A started node process whose output is relayed with a ``[name]`` prefix."""

    def __init__(self, spec: NodeSpec, env: dict, quiet: bool, out=print):
        self.spec = spec
        self._out = out
        self.tail: list[str] = []
        self.proc = subprocess.Popen([sys.executable, "-m", spec.module, "--ros-args", *spec.ros_args],
                                     env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        self._relay = threading.Thread(target=self._pump, args=(quiet,), daemon=True)
        self._relay.start()

    def _pump(self, quiet: bool) -> None:
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.tail = (self.tail + [line])[-20:]
            if not quiet:
                self._out(f"[{self.spec.name}] {line}")

    def stop(self, timeout: float) -> int:
        """SIGINT, then SIGKILL if it has not exited after ``timeout`` s; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._relay.join(timeout=2)
        return self.proc.returncode


def run_processes(specs: list[NodeSpec], env: dict, timeout: float, quiet: bool,
                  out=None) -> tuple[int, str]:
    """Run the graph; (exit code, error message or ''). ``out`` prints the relayed node output."""
    out = out or (lambda line: print(line, flush=True))
    running = [Running(s, env, quiet, out) for s in specs]
    sim = running[-1]
    deadline = time.monotonic() + timeout
    error = ""
    try:
        while sim.proc.poll() is None:
            dead = [r for r in running[:-1] if r.proc.poll() is not None]
            if dead:
                error = "; ".join(f"node /{r.spec.name} exited with code {r.proc.returncode} before the run ended"
                                  + (f": {r.tail[-1]}" if r.tail else "") for r in dead)
                break
            if time.monotonic() > deadline:
                error = f"the run did not end within {timeout} s"
                break
            time.sleep(0.05)
    except KeyboardInterrupt:
        error = "interrupted"
    codes = {}
    # Simulator first (if it still runs), then controllers, recorder last: it must see every message.
    codes[sim.spec.name] = sim.stop(10.0)
    recorders = [r for r in running[:-1] if r.spec.module == "arm_graph.recorder_node"]
    for r in running[:-1]:
        if r not in recorders:
            codes[r.spec.name] = r.stop(10.0)
    for r in recorders:
        codes[r.spec.name] = r.stop(30.0)
    if not error:
        failed = [f"/{n} exited with code {c}" for n, c in codes.items() if c != 0]
        error = "; ".join(failed)
    return (0 if not error else 1), error


def run_composed(specs: list[NodeSpec], env: dict) -> tuple[int, str]:
    """All nodes in this process, on one executor (the same node classes)."""
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS"):
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)
    from arm_interfaces.node_runtime import run

    def make():
        nodes = []
        for s in specs:
            cli = ["--ros-args", *s.ros_args]
            if s.module == "stanford_arm_sim.sim_node":
                from stanford_arm_sim.sim_node import ArmSimNode
                nodes.append(ArmSimNode(cli_args=cli))
            elif s.module == "nn_controllers.controller_node":
                from nn_controllers.controller_node import JointControllerNode
                nodes.append(JointControllerNode(s.name, cli_args=cli))
            elif s.module == "rule_supervisor.supervisor_node":
                from rule_supervisor.supervisor_node import SupervisorNode
                nodes.append(SupervisorNode(cli_args=cli))
            else:
                from arm_graph.recorder_node import BagRecorder
                nodes.append(BagRecorder(cli_args=cli))
        # Finish order: simulator, controllers, recorder.
        return [nodes[-1]] + [n for n in nodes[:-1] if n.get_name() != topics.RECORDER_NODE] + \
               [n for n in nodes[:-1] if n.get_name() == topics.RECORDER_NODE]

    code = run(make, args=[])
    return code, ("" if code == 0 else f"composed graph exited with code {code}")


def print_summary(metrics: dict) -> None:
    names = ("joint_1", "joint_2", "joint_3")
    print(f"scenario {metrics['scenario']}: {metrics['steps']} steps, status {metrics['status']}"
          + (f" ({metrics['message']})" if metrics.get("message") else ""))
    print("  RMS joint error: " + ", ".join(f"{n} {e:.3e}" for n, e in zip(names, metrics["rms_joint_error"])))
    print("  max joint error: " + ", ".join(f"{n} {e:.3e}" for n, e in zip(names, metrics["max_joint_error"])))
    print(f"  end effector: RMS {metrics['rms_ee_error']:.3e} m, max {metrics['max_ee_error']:.3e} m")
    print(f"  saturations {metrics['saturations']}, end-stop hits {metrics['limit_hits']}, "
          f"rejected commands {metrics['rejected_commands']}, deadline misses {metrics['deadline_misses']}")
    if metrics.get("steps_per_second"):
        print(f"  {metrics['steps_per_second']:.0f} steps/s ({metrics['wall_time']:.2f} s wall)")
    if "period_jitter_p99" in metrics:
        print(f"  period jitter p99 {metrics['period_jitter_p99'] * 1e3:.3f} ms, "
              f"max {metrics['period_jitter_max'] * 1e3:.3f} ms")


def parse_args(argv):
    from nn_controllers.registry import controller_names

    ap = argparse.ArgumentParser(prog="arm_launch", description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="print the scenarios, one a line, name first, and exit")
    ap.add_argument("--scenario", default="composite", help="bundled scenario name or path (default composite)")
    ap.add_argument("--controller", default="pid", choices=controller_names(), help="control law (default pid)")
    ap.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    ap.add_argument("--supervisor", default=None, choices=("rules", "classifier", "off"),
                    help="run the supervisor node that picks each MRAC joint's variant (default: none)")
    ap.add_argument("--duration", type=float, default=None, help="run length (s) instead of the scenario's")
    ap.add_argument("--bag", default=None, help="record the run into this bag folder")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag folder")
    ap.add_argument("--composed", action="store_true", help="run every node in this process on one executor")
    ap.add_argument("--params-file", default=None, help="controller parameter file (ROS 2 --params-file format)")
    ap.add_argument("--control-period", type=float, default=0.01, help="sampling period T (s)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="ROS_DOMAIN_ID (default: the environment's, 0 when unset; with --isolated: "
                         "one no other launch or test on this machine holds)")
    ap.add_argument("--isolated", action="store_true",
                    help="run on a private domain with localhost-only discovery, so that parallel "
                         "runs never hear each other (the tests and the benchmark use it)")
    ap.add_argument("--timeout", type=float, default=600.0, help="give up after this many seconds")
    ap.add_argument("--metrics-out", default=None, help="also write the metrics JSON here")
    ap.add_argument("--plot", default=None, help="write a PNG of the recorded run here (needs --bag)")
    ap.add_argument("--extra-subscribers", type=int, default=0, metavar="N",
                    help="sample 0 also waits for N more subscribers of the simulator's topics "
                         "(a tool of yours that must see the whole run)")
    ap.add_argument("--quiet", action="store_true", help="do not relay the nodes' output")
    args = ap.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        ap.error("--duration must be positive")
    if not args.control_period > 0:
        ap.error("--control-period must be positive")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        ap.error("--domain-id must be in 0..232")
    if not 0 <= args.extra_subscribers <= 32:
        ap.error("--extra-subscribers must be in 0..32")
    if args.timeout <= 0:
        ap.error("--timeout must be positive")
    if args.plot and not args.bag:
        ap.error("--plot needs --bag")
    return args


def main(argv=None) -> int:
    from stanford_arm_sim.scenario import ScenarioError, list_scenarios, load_scenario

    args = parse_args(argv)
    if args.list:
        for name, description in list_scenarios():
            print(f"{name}  {description}")
        return 0
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"arm_launch: error: {exc}", file=sys.stderr)
        return 2
    if args.bag and Path(args.bag).exists() and not args.overwrite:
        print(f"arm_launch: error: bag folder {args.bag} exists; pass --overwrite or choose another", file=sys.stderr)
        return 2
    try:
        env = isolated_env(args.domain_id) if args.isolated else user_env(args.domain_id)
    except ValueError as exc:
        print(f"arm_launch: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"arm_launch: error: {exc}", file=sys.stderr)
        return 1
    # One live line (sample k of N, steps/s) on a terminal only; its monitor is one more subscriber.
    progress = sys.stdout.isatty() and not args.composed
    if progress:
        args.extra_subscribers += 1
    with tempfile.TemporaryDirectory() as tmp:
        metrics_file = os.path.join(tmp, "metrics.json")
        specs = graph_nodes(args, metrics_file)
        print(f"arm_launch: {args.scenario} with {args.controller}, {args.mode}, "
              f"{'composed' if args.composed else f'{len(specs)} processes'}, ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}"
              + (" (isolated, localhost only)" if args.isolated else ""),
              flush=True)
        if args.composed:
            code, error = run_composed(specs, env)
        elif progress:
            from arm_graph.progress_node import ProgressLine, SampleMonitor

            steps = int(round((args.duration or scenario.duration) / args.control_period))
            line = ProgressLine(sys.stdout, steps)
            monitor = SampleMonitor(env, args.control_period, line).start()
            try:
                code, error = run_processes(specs, env, args.timeout, args.quiet, out=line.println)
            finally:
                monitor.stop()
        else:
            code, error = run_processes(specs, env, args.timeout, args.quiet)
        metrics = json.loads(Path(metrics_file).read_text()) if Path(metrics_file).exists() else None
    if metrics is not None:
        print_summary(metrics)
        if args.metrics_out:
            Path(args.metrics_out).write_text(json.dumps(metrics, indent=2))
        if metrics["status"] != "finished":
            code, error = 1, error or metrics.get("message", metrics["status"])
    elif not error:
        code, error = 1, "the simulator wrote no metrics"
    if args.plot and code == 0:
        from arm_graph.bag_analysis import run_log_from_bag
        from arm_graph.bag_report import run_title
        from arm_graph.plotting import plot_run
        supervisor = args.supervisor if args.supervisor != "off" else None
        plot_run(run_log_from_bag(args.bag, args.control_period), args.plot,
                 title=run_title(args.scenario, args.controller, supervisor, args.mode))
        print(f"plot: {args.plot}")
    if args.bag:
        print(f"bag: {args.bag}")
    if error:
        print(f"arm_launch: error: {error}", file=sys.stderr)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
