"""``arm_launch``: start the whole graph for one scenario, wait for it, stop it cleanly.

Every node is its own process (``--composed``: all of them in this process on
one executor). As any ROS 2 launcher, it runs them on the domain of the shell
it was started from (``ROS_DOMAIN_ID``, 0 when unset) with that shell's
discovery settings (``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``), so
``ros2 node list`` in a second shell of the same environment sees the graph.
``--isolated`` instead claims a domain no other launch or test on this machine
holds, with localhost-only discovery, so that parallel runs never hear each
other (the tests and the benchmark use it). Start order: recorder, controllers,
simulator; the simulator waits until all of them are matched (and each
controller and the supervisor subscribe to its samples only once their own
publishers have matched every subscriber counted here), runs the scenario and
exits; then the controllers and last the recorder get SIGINT, so
the bag holds every message. If a node dies before the end, the rest are
stopped and the launcher exits non-zero naming it.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

from arm_interfaces import topics
from arm_interfaces.yaml_io import load_json


@dataclass
class NodeSpec:
    """A node to start: its ROS name, the module whose ``main`` runs it, the console script
    that calls that ``main`` (what ``ros2 run nn_arm_control <executable>`` starts), its ROS
    arguments."""

    name: str
    module: str
    executable: str
    ros_args: list = field(default_factory=list)


@dataclass(frozen=True)
class GraphOptions:
    """What the graph is started with: ``arm_launch``'s options and the launch arguments of
    ``launch/arm.launch.py`` both become one of these, and :func:`graph_nodes` turns it into
    the node list, so the two front ends cannot start different graphs."""

    scenario: str = "composite"
    controller: str = "pid"
    supervisor: str | None = None       # None, "rules", "classifier" or "off"
    mode: str = "lockstep"
    duration: float | None = None       # None: the scenario's own
    drop_late_events: bool = False      # a duration may end the scenario before some of its events
    bag: str | None = None
    overwrite: bool = False
    params_file: str | None = None      # None: the controller type's bundled file
    control_period: float = 0.01
    extra_subscribers: int = 0
    use_sim_time: bool | None = None    # the recorder's log times: None = simulated in lockstep only
    compress: str = "none"              # the bag's MCAP chunk compression: none or zstd

    @classmethod
    def from_args(cls, args) -> "GraphOptions":
        """The options of a parsed ``arm_launch`` command line."""
        return cls(**{f.name: getattr(args, f.name) for f in fields(cls)})


def _p(name, value) -> list:
    """``-p name:=value`` with ``value`` written so that rcl, which reads it as YAML, gets it back:
    text stays text, a list of strings is a string array."""
    if isinstance(value, bool):
        value = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        value = json.dumps([str(x) for x in value])   # a YAML flow sequence of quoted strings
    elif isinstance(value, str):
        from arm_interfaces.yaml_io import load_yaml_text

        try:
            same = load_yaml_text(value) == value
        except ValueError:
            same = False
        if not same:
            # rcl reads a -p value as YAML: off, yes, 1e3 or a: b would not stay text.
            value = "'" + value.replace("'", "''") + "'"
    return ["-p", f"{name}:={value}"]


def graph_nodes(options: GraphOptions, metrics_file: str = "") -> list[NodeSpec]:
    """The recorder (if any), the controller nodes, the supervisor (if any) and the simulator,
    in start order; ``metrics_file``: where the simulator writes the run's metrics ('' none)."""
    from nn_controllers.registry import controller_type
    from nn_controllers.registry import default_params_file
    from rule_supervisor.registry import units_read_state
    from stanford_arm_sim.dh import ARM_JOINTS

    o = options
    cls = controller_type(o.controller)
    names = ARM_JOINTS
    params_file = o.params_file or default_params_file(cls.params_file_name())
    common = _p("control_period", o.control_period)
    specs = []
    if o.bag:
        # What the run is, in metadata.yaml (custom_data), for arm_bag_report.
        run = {"scenario": o.scenario, "controller": o.controller, "supervisor": o.supervisor or "",
               "mode": o.mode, "control_period": repr(float(o.control_period))}
        sim_time = o.mode == "lockstep" if o.use_sim_time is None else o.use_sim_time
        specs.append(NodeSpec(topics.RECORDER_NODE, "arm_graph.recorder_node", "bag_recorder",
                              _p("output", os.path.abspath(o.bag)) + _p("overwrite", o.overwrite)
                              + _p("log_sim_time", sim_time) + _p("compression", o.compress)
                              + _p("custom_data", [f"{k}={v}" for k, v in run.items()])))
    joints = [None] if cls.centralized else list(names)
    supervised = o.supervisor is not None
    # In lockstep each supervised controller steps k+1 once the supervisor has settled k.
    gated = supervised and o.mode == "lockstep"
    recorded = 1 if o.bag else 0
    # Every node joins the run (subscribes to the simulator's samples, which the simulator
    # waits for) only once its own publishers have matched all of their subscribers.
    for joint in joints:
        node = topics.controller_node_name(joint)
        ros = ["-r", f"__node:={node}"] + _p("joint", joint or "all") + _p("controller", o.controller) + common
        ros += _p("required_command_subscribers", 1 + recorded) + \
            _p("required_status_subscribers", recorded + int(supervised)) + \
            _p("required_status_text_subscribers", recorded) + \
            _p("required_parameter_event_subscribers", recorded)
        if gated:
            ros += _p("wait_for_supervisor", True)
        if o.params_file or Path(params_file).exists():
            ros += ["--params-file", str(params_file)]
        specs.append(NodeSpec(node, "nn_controllers.controller_node", "joint_controller", ros))
    n_ctrl = len(joints)
    if supervised:
        # The controllers and the simulator take /supervisor/settled in lockstep only.
        specs.append(NodeSpec(topics.SUPERVISOR_NODE, "rule_supervisor.supervisor_node", "supervisor",
                              _p("mode", o.supervisor) + _p("lockstep", o.mode == "lockstep") + common
                              + _p("required_subscribers", (n_ctrl + 1) * int(gated) + recorded)
                              + _p("required_decision_subscribers", recorded)))
    sim = (_p("scenario", o.scenario) + _p("mode", o.mode) + common
           + _p("duration", float(o.duration or 0.0))
           # The supervisor takes /joint_states only if a unit it can run reads the state; it always
           # takes /arm_status/values, which the simulator sends only to matched readers.
           + _p("required_subscribers", n_ctrl + recorded + int(supervised and units_read_state()) + o.extra_subscribers)
           + _p("required_values_subscribers", recorded + int(supervised))
           + _p("wait_for_supervisor", gated)
           + _p("required_command_publishers", n_ctrl) + _p("metrics_file", metrics_file))
    specs.append(NodeSpec(topics.SIM_NODE, "stanford_arm_sim.sim_node", "arm_sim", sim))
    return specs


# How long the nodes may take to stop once asked (they bound their own final flush below this).
STOP_TIMEOUT_S = 10.0
TAIL_LINES = 60           # of each node's output, kept for its error report and stack dump
DEFAULT_TIMEOUT_S = 600.0
RECORDER_STOP_TIMEOUT_S = 30.0

_claimed: list = []  # (domain, lock file) held open until release_domains() or the end of the process


# The domains this process or an ancestor holds, passed down to child processes (a test claims
# a domain, then starts arm_launch --domain-id on it: the lock is the test's, for its children too).
HELD_DOMAINS_ENV = "NN_ARM_CONTROL_HELD_DOMAINS"


def _try_lock(d: int) -> bool:
    import fcntl

    folder = Path(tempfile.gettempdir()) / "nn_arm_control_domains"
    folder.mkdir(exist_ok=True)
    f = open(folder / f"{d}.lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return False
    _claimed.append((d, f))
    held = [x for x in os.environ.get(HELD_DOMAINS_ENV, "").split(",") if x]
    os.environ[HELD_DOMAINS_ENV] = ",".join(held + [str(d)])
    return True


def claimed_domains() -> int:
    """How many domain locks this process holds (a mark for :func:`release_domains`)."""
    return len(_claimed)


def release_domains(mark: int = 0) -> None:
    """Let go of the domains this process claimed after ``mark`` (:func:`claimed_domains`): a test
    suite claims one per test, and a process that kept them all would run out of the 200."""
    released = set()
    while len(_claimed) > mark:
        d, f = _claimed.pop()
        f.close()   # closing the file drops its flock
        released.add(str(d))
    held = [x for x in os.environ.get(HELD_DOMAINS_ENV, "").split(",") if x and x not in released]
    os.environ[HELD_DOMAINS_ENV] = ",".join(held)


def claim_domain(low: int = 1, high: int = 200, exclude=()) -> int:
    """A ROS_DOMAIN_ID no other process on this machine has claimed: an exclusive lock on
    ``<tmp>/nn_arm_control_domains/<id>.lock``, held until this process exits, so that
    concurrent launches and test runs never share a domain; never one of ``exclude``."""
    skip = set(exclude)
    candidates = [d for d in range(low, high + 1) if d not in skip]
    random.SystemRandom().shuffle(candidates)
    for d in candidates:
        if _try_lock(d):
            return d
    raise RuntimeError(f"every ROS_DOMAIN_ID in {low}..{high} is claimed by another process")


def lock_domain(d: int) -> None:
    """Hold the lock of an explicitly chosen ROS_DOMAIN_ID as :func:`claim_domain` holds its
    own; ValueError if another launch or test on this machine holds it (two graphs on one
    domain mix their messages). A domain an ancestor process holds is ours to use."""
    if str(d) in os.environ.get(HELD_DOMAINS_ENV, "").split(","):
        return
    if not _try_lock(d):
        raise ValueError(f"ROS_DOMAIN_ID {d} is in use by another arm_launch or test on this machine "
                         "(two graphs on one domain mix their messages); choose another --domain-id "
                         "(or ROS_DOMAIN_ID), or pass --isolated for a free one")


def isolated_env(domain_id: int | None) -> dict:
    """This process's environment on its own DDS domain, discovering only on localhost."""
    env = dict(os.environ)
    if domain_id is None:
        # Never the environment's own domain: the user's other graph is there, and no lock says so.
        own = env.get("ROS_DOMAIN_ID", "").strip()
        domain_id = claim_domain(exclude={int(own)} if own.isdigit() else ())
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


class Running:
    """A started node process whose output is relayed with a ``[name]`` prefix."""

    def __init__(self, spec: NodeSpec, env: dict, quiet: bool, out=print):
        self.spec = spec
        self._out = out
        self.tail: list[str] = []
        self.stuck = ""      # where a node that would not stop was, from its stack dump
        self.teardown_hang = False   # killed while hung in rclpy's teardown, its run complete
        self.lines = 0       # lines of output so far
        # Through arm_graph.die_with_parent, which sets the node's die-with-parent signal in the
        # child itself: no preexec_fn (unsafe while the relay threads of the nodes started
        # before are alive).
        self.proc = subprocess.Popen([sys.executable, "-m", "arm_graph.die_with_parent", str(os.getpid()),
                                      spec.module, "--ros-args", *spec.ros_args],
                                     env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self._relay = threading.Thread(target=self._pump, args=(quiet,), daemon=True)
        self._relay.start()

    def _pump(self, quiet: bool) -> None:
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.tail = (self.tail + [line])[-TAIL_LINES:]
            self.lines += 1
            if not quiet:
                self._out(f"[{self.spec.name}] {line}")


_TRACEBACK = "Traceback (most recent call last):"
# rcutils/rclpy log lines: "[LEVEL] [time] [logger]: text".
_LOG_LEVEL = re.compile(r"^\s*\[(DEBUG|INFO|WARN|ERROR|FATAL)\]")


def node_error_line(tail: list[str]) -> str:
    """The line of a node's output that says why it failed, '' if none does.

    In order: the node's own one-line error (``error: ...``, as :mod:`arm_interfaces.node_runtime`
    prints it); the exception line that ends a Python traceback; the last line logged at
    ERROR or FATAL; the last line that mentions an error and is not logged at a lower level
    (rcutils' "[WARN] ... Error occurred at:" is a side effect of the failure, not its cause).
    """
    lines = [line.strip() for line in tail]
    for line in reversed(lines):
        if line.startswith("error: "):
            return line
    starts = [i for i, line in enumerate(lines) if line == _TRACEBACK]
    if starts:
        # The exception line: not indented (frames and code are), not a log line.
        exception = [t.strip() for t in tail[starts[-1] + 1:]
                     if t.strip() and not t[0].isspace() and not _LOG_LEVEL.match(t)]
        if exception:
            return exception[-1]
    for line in reversed(lines):
        level = _LOG_LEVEL.match(line)
        if level and level.group(1) in ("ERROR", "FATAL"):
            return line
    for line in reversed(lines):
        level = _LOG_LEVEL.match(line)
        if re.search(r"\berror\b", line, re.IGNORECASE) and not level:
            return line
    return ""


def _exit_report(r: Running, ended_early: bool) -> str:
    if r.stuck:
        return f"node /{r.spec.name} did not stop on SIGINT and was killed; it was at {r.stuck}"
    code = r.proc.returncode
    when = " before the run ended" if ended_early else ""
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"node /{r.spec.name} was killed by {name}{when}"
    why = node_error_line(r.tail)
    return f"node /{r.spec.name} exited with code {code}{when}" + (f": {why}" if why else "")


_THREAD = re.compile(r"^(Current thread|Thread) 0x[0-9a-f]+")


def main_thread_frames(dump: list[str]) -> list[str]:
    """The main thread's frames, innermost first, in a faulthandler dump of every thread: its last
    block (the threads are listed newest first); every frame if the dump names no thread."""
    blocks: list[list[str]] = [[]]
    for line in dump:
        if _THREAD.match(line.strip()):
            blocks.append([])
        elif line.strip().startswith("File "):
            blocks[-1].append(line.strip())
    return next((b for b in reversed(blocks) if b), [])


def in_rclpy_teardown(frames: list[str]) -> bool:
    """Whether a main thread at ``frames`` is in rclpy's teardown of a node or of its context:
    ``arm_interfaces.node_runtime.run`` destroys them only after the nodes have finished."""
    return any(f.endswith(" in destroy_node") or ("rclpy" in f and f.endswith(" in shutdown")) for f in frames)


def _where_stuck(r: Running) -> str:
    """Ask a node that does not stop for its Python stacks (SIGUSR1: faulthandler, registered
    by arm_interfaces.node_runtime) and sum up the main thread's innermost frames; note whether
    it hangs in rclpy's teardown (``r.teardown_hang``, unless the node said it failed)."""
    mark = r.lines
    r.proc.send_signal(signal.SIGUSR1)
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline and r.lines == mark:
        time.sleep(0.05)
    time.sleep(0.3)   # the rest of the dump
    dump = r.tail[-(r.lines - mark):] if r.lines > mark else []
    frames = main_thread_frames(dump)
    # The node's own guard (node_runtime.DESTROY_TIMEOUT_S) needs the GIL; a teardown that hangs
    # in C holding it outlasts the guard, so the launcher is the one to tell.
    before = [line.strip() for line in r.tail[:len(r.tail) - len(dump)]]
    failed = any(line.startswith("error: ") or line == _TRACEBACK for line in before)   # as node_runtime says it
    r.teardown_hang = in_rclpy_teardown(frames) and not failed
    return "; ".join(frames[:3]) or "an unknown place (no stack dump)"


def _stop_all(runs: list[Running], timeout: float) -> dict:
    """SIGINT to every one of ``runs`` at once, SIGKILL to those still running after ``timeout`` s;
    their exit codes, 0 for one killed while hung in rclpy's teardown after it had finished without
    an error (``Running.teardown_hang``: its run was complete). At once, so a dead peer that every
    node waits for costs its wait once."""
    for r in runs:
        if r.proc.poll() is None:
            r.proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for r in runs:
        try:
            r.proc.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            r.stuck = _where_stuck(r)
            r.proc.kill()
            r.proc.wait()
    for r in runs:
        r._relay.join(timeout=2)
    return {r.spec.name: 0 if r.teardown_hang else r.proc.returncode for r in runs}


def run_processes(specs: list[NodeSpec], env: dict, timeout: float, quiet: bool,
                  out=None) -> tuple[int, str]:
    """Run the graph; (exit code, error message or ''). ``out`` prints the relayed node output."""
    out = out or (lambda line: print(line, flush=True))
    running: list[Running] = []
    deadline = time.monotonic() + timeout
    error = ""
    try:
        for s in specs:
            running.append(Running(s, env, quiet, out))
        sim = running[-1]
        while sim.proc.poll() is None:
            dead = [r for r in running[:-1] if r.proc.poll() is not None]
            if dead:
                error = "; ".join(_exit_report(r, True) for r in dead)
                break
            if time.monotonic() > deadline:
                error = f"the run did not end within {timeout} s"
                break
            time.sleep(0.05)
    except KeyboardInterrupt as exc:
        error = str(exc) or "interrupted"
    # The simulator and the controllers (and supervisor) together, the recorder last: it must
    # see every message. Each node bounds its own final flush (a few seconds at most).
    recorders = [r for r in running if r.spec.module == "arm_graph.recorder_node"]
    others = [r for r in reversed(running) if r not in recorders]
    while True:
        try:
            codes = _stop_all(others, STOP_TIMEOUT_S)
            codes.update(_stop_all(recorders, RECORDER_STOP_TIMEOUT_S))
            break
        except KeyboardInterrupt:   # a second signal while stopping: finish stopping all the same
            continue
    for r in running:
        if r.teardown_hang:
            print(f"arm_launch: warning: node /{r.spec.name} hung in rclpy's teardown after it had finished "
                  f"and was killed; its run was complete (it was at {r.stuck})", file=sys.stderr, flush=True)
    if not error:
        error = "; ".join(_exit_report(r, False) for r in running if codes[r.spec.name] != 0)
    return (0 if not error else 1), error


def run_composed(specs: list[NodeSpec], env: dict) -> tuple[int, str]:
    """All nodes in this process, on one executor (the same node classes)."""
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS"):
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)
    from arm_interfaces.node_runtime import StopFlag, run

    made = []   # the simulator, once built: it ends the run by itself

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
        made.append(nodes[-1])
        return [nodes[-1]] + [n for n in nodes[:-1] if n.get_name() != topics.RECORDER_NODE] + \
               [n for n in nodes[:-1] if n.get_name() == topics.RECORDER_NODE]

    # run() stops the nodes on SIGINT/SIGTERM/SIGHUP itself (so that they finish and the bag
    # closes); which signal it was decides the report, as in run_processes.
    stop = StopFlag()
    code = run(make, args=[], stop=stop)
    if made and made[0].exit_code is not None:
        return code, ("" if code == 0 else f"composed graph exited with code {code}")   # a late signal
    if stop.signal_name == "SIGINT":
        return 1, "interrupted"
    if stop.signal_name:
        for sig in (signal.SIGTERM, signal.SIGHUP):   # as _on_sigterm: the report must not be interrupted
            signal.signal(sig, signal.SIG_IGN)
        return 1, f"stopped by {stop.signal_name}"
    return code, ("" if code == 0 else f"composed graph exited with code {code}")


def print_summary(metrics: dict) -> None:
    names = ("joint_1", "joint_2", "joint_3")
    print(f"scenario {metrics['scenario']}: {metrics['steps']} steps, status {metrics['status']}"
          + (f" ({metrics['message']})" if metrics.get("message") else ""))
    print("  RMS joint error: " + ", ".join(f"{n} {e:.3e}" for n, e in zip(names, metrics["rms_joint_error"])))
    print("  max joint error: " + ", ".join(f"{n} {e:.3e}" for n, e in zip(names, metrics["max_joint_error"])))
    print(f"  end effector: RMS {metrics['rms_ee_error']:.3e} m, max {metrics['max_ee_error']:.3e} m")
    print(f"  saturations {metrics['saturations']}, end-stop hits {metrics['limit_hits']}, "
          f"rejected commands {metrics['rejected_commands']}, deadline misses {metrics['deadline_misses']}"
          + (f", command conflicts {metrics['command_conflicts']}" if metrics.get("command_conflicts") else ""))
    if metrics.get("steps_per_second"):
        print(f"  {metrics['steps_per_second']:.0f} steps/s ({metrics['wall_time']:.2f} s wall)")
    if "period_jitter_p99" in metrics:
        print(f"  period jitter p99 {metrics['period_jitter_p99'] * 1e3:.3f} ms, "
              f"max {metrics['period_jitter_max'] * 1e3:.3f} ms")


LAUNCH_EXAMPLES = """examples:
  arm_launch --scenario composite --controller mrac2 --supervisor classifier --bag bags/demo --plot bags/demo.png
  arm_launch --scenario step --controller pid --mode realtime --duration 2 --bag bags/rt --compress zstd
  arm_launch --list                                    # the bundled scenarios
  arm_launch --isolated --scenario step --quiet        # on a private domain, no node output
"""


def parse_args(argv):
    from nn_controllers.registry import controller_names

    ap = argparse.ArgumentParser(prog="arm_launch", description=__doc__.splitlines()[0], epilog=LAUNCH_EXAMPLES,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="print the scenarios, one a line, name first, and exit")
    ap.add_argument("--scenario", default="composite", help="bundled scenario name or path (default composite)")
    ap.add_argument("--controller", default="pid", choices=controller_names(), help="control law (default pid)")
    ap.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"),
                    help="lockstep: each sample waits for every controller's command, as fast as the graph "
                         "allows and reproducible bit for bit; realtime: a wall-clock timer at the control "
                         "period, late commands count as deadline misses (default lockstep)")
    ap.add_argument("--supervisor", default=None, choices=("rules", "classifier", "off"),
                    help="run the supervisor node that picks each MRAC joint's variant (default: none)")
    ap.add_argument("--duration", type=float, default=None, help="run length (s) instead of the scenario's")
    ap.add_argument("--drop-late-events", action="store_true",
                    help="let --duration end the scenario before some of its events (refused otherwise)")
    ap.add_argument("--bag", default=None, help="record the run into this bag folder")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag folder")
    ap.add_argument("--compress", default="none", choices=("none", "zstd"),
                    help="MCAP chunk compression of the bag (default none, as rosbag2; zstd: about 4x smaller)")
    ap.add_argument("--use-sim-time", action=argparse.BooleanOptionalAction, default=None,
                    help="log the bag's messages at their simulated time (/clock, header stamps), as "
                         "ros2 bag record --use-sim-time, instead of their wall-clock receive time "
                         "(default: on in lockstep, off in realtime)")
    ap.add_argument("--composed", action="store_true", help="run every node in this process on one executor")
    ap.add_argument("--params-file", default=None, help="controller parameter file (ROS 2 --params-file format)")
    ap.add_argument("--control-period", type=float, default=0.01, help="sampling period T (s)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="ROS_DOMAIN_ID (default: the environment's, 0 when unset; with --isolated: "
                         "one no other launch or test on this machine holds)")
    ap.add_argument("--isolated", action="store_true",
                    help="run on a private domain with localhost-only discovery, so that parallel "
                         "runs never hear each other (the tests and the benchmark use it)")
    ap.add_argument("--timeout", type=float, default=None,
                    help=f"give up after this many seconds (default {DEFAULT_TIMEOUT_S:g}; not with --composed)")
    ap.add_argument("--metrics-out", default=None, help="also write the metrics JSON here")
    ap.add_argument("--plot", default=None, help="write a PNG of the recorded run here (needs --bag)")
    ap.add_argument("--extra-subscribers", type=int, default=0, metavar="N",
                    help="sample 0 also waits for N more subscribers of /joint_states and /reference/trajectory "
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
    if args.plot and not args.bag:
        ap.error("--plot needs --bag")
    if args.plot:
        plot, bag = Path(args.plot).resolve(), Path(args.bag).resolve()
        if plot == bag or bag in plot.parents:
            ap.error(f"--plot {args.plot} is {'the bag folder' if plot == bag else 'inside the bag folder'} "
                     f"--bag {args.bag}; write the plot outside the bag")
    if (args.compress != "none" or args.use_sim_time is not None) and not args.bag:
        ap.error("--compress and --use-sim-time set the bag's recording: they need --bag")
    return args


class Stopped(KeyboardInterrupt):
    """The launcher was asked to stop by a signal other than SIGINT (the message says which)."""


def _on_sigterm(signum, frame) -> None:
    for sig in (signal.SIGTERM, signal.SIGHUP):   # once: the stop that follows must not be interrupted
        signal.signal(sig, signal.SIG_IGN)
    raise Stopped(f"stopped by {signal.Signals(signum).name}")


def check_options(options: GraphOptions, **launcher_only):
    """:func:`arm_graph.run_checks.check_run` for these graph options (``launcher_only``: what
    only ``arm_launch`` has, outputs, timeout, composed); the run plan, or ValueError. The
    ``ros2 launch`` file makes the same checks before it starts a node."""
    from arm_graph.run_checks import check_run

    o = options
    return check_run([o.scenario], [o.controller], control_period=o.control_period, duration=o.duration,
                     drop_late_events=o.drop_late_events, params_file=o.params_file, supervisor=o.supervisor,
                     bag=o.bag, overwrite=o.overwrite, **launcher_only)


def check_args(args):
    """:func:`check_options` for this command line: the run plan, or ValueError."""
    return check_options(GraphOptions.from_args(args),
                         outputs=[("--plot", args.plot), ("--metrics-out", args.metrics_out)],
                         timeout=args.timeout, composed=args.composed)


def main(argv=None) -> int:
    from stanford_arm_sim.scenario import list_scenarios

    args = parse_args(argv)
    if args.list:
        for name, description in list_scenarios():
            print(f"{name}  {description}")
        return 0
    try:
        plan = check_args(args)
    except ValueError as exc:   # ScenarioError is one
        print(f"arm_launch: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    try:
        if args.isolated:
            env = isolated_env(args.domain_id)   # a claimed domain is held already; an explicit one is locked
            if args.domain_id is not None:
                lock_domain(args.domain_id)
        else:
            env = user_env(args.domain_id)
            lock_domain(int(env["ROS_DOMAIN_ID"]))
    except ValueError as exc:
        print(f"arm_launch: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"arm_launch: error: {exc}", file=sys.stderr)
        return 1
    for note in plan.notes:
        print(f"arm_launch: note: {note}", file=sys.stderr)
    timeout = DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout
    # One live line (sample k of N, steps/s) on a terminal only; its monitor is one more subscriber.
    progress = sys.stdout.isatty() and not args.composed
    if progress:
        args.extra_subscribers += 1
    stop_signals = (signal.SIGTERM, signal.SIGHUP)
    previous = {sig: signal.signal(sig, _on_sigterm) for sig in stop_signals}
    stopped_by, metrics = None, None
    try:
        with tempfile.TemporaryDirectory(prefix="arm_launch_") as tmp:
            metrics_file = os.path.join(tmp, "metrics.json")
            specs = graph_nodes(GraphOptions.from_args(args), metrics_file)
            print(f"arm_launch: {args.scenario} with {args.controller}, {args.mode}, "
                  f"{'composed' if args.composed else f'{len(specs)} processes'}, "
                  f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}" + (" (isolated, localhost only)" if args.isolated else ""),
                  flush=True)
            if args.composed:
                code, error = run_composed(specs, env)
            elif progress:
                from arm_graph.progress_node import ProgressLine, SampleMonitor

                steps = plan.scenarios[0].steps(args.control_period)
                line = ProgressLine(sys.stdout, steps)
                monitor = SampleMonitor(env, args.control_period, line).start()
                try:
                    code, error = run_processes(specs, env, timeout, args.quiet, out=line.println)
                finally:
                    monitor.stop()
            else:
                code, error = run_processes(specs, env, timeout, args.quiet)
            metrics = load_json(metrics_file, "metrics file") if Path(metrics_file).exists() else None
    except Stopped as exc:   # outside the run itself (run_processes stops the nodes it started)
        code, error = 1, str(exc)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if error.startswith("stopped by SIG"):
        stopped_by = signal.Signals[error.split()[-1]]
    if metrics is not None:
        print_summary(metrics)
        if args.metrics_out:
            try:
                Path(args.metrics_out).write_text(json.dumps(metrics, indent=2))
            except OSError as exc:   # checked before the run; gone since
                code, error = 1, error or f"cannot write --metrics-out {args.metrics_out}: {exc.strerror or exc}"
        if metrics["status"] != "finished":
            code, error = 1, error or metrics.get("message", metrics["status"])
    elif not error:
        code, error = 1, "the simulator wrote no metrics"
    if args.plot and code == 0:
        from arm_graph.bag_analysis import read_run_from_bag
        from arm_graph.bag_report import run_title
        from arm_graph.plotting import plot_run
        log, foreign = read_run_from_bag(args.bag, args.control_period)
        if foreign:
            print(f"arm_launch: note: {foreign} /joint_states messages in the bag were not the simulator's "
                  f"and are left out of the plot", file=sys.stderr)
        supervisor = args.supervisor if args.supervisor != "off" else None
        plot_run(log, args.plot, title=run_title(args.scenario, args.controller, supervisor, args.mode))
        print(f"plot: {args.plot}")
    if args.bag:
        print(f"bag: {args.bag}")
    if error:
        print(f"arm_launch: error: {error}", file=sys.stderr)
    if stopped_by:
        return 128 + stopped_by
    return code


if __name__ == "__main__":
    raise SystemExit(main())
