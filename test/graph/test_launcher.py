"""End-to-end tests of arm_launch: listing, bad arguments, a node that dies, clean runs."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from ros_harness import fresh_domain
from stanford_arm_sim.scenario import list_scenarios

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)


def launch(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                           *args],
                          capture_output=True, text=True, timeout=timeout)


def test_list_prints_one_scenario_a_line_name_first():
    r = launch("--list")
    assert r.returncode == 0
    lines = r.stdout.strip().splitlines()
    assert [line.split()[0] for line in lines] == [name for name, _ in list_scenarios()]
    assert "composite" in [line.split()[0] for line in lines]


@pytest.mark.parametrize("args, needle", [
    (["--scenario", "no_such_motion"], "unknown scenario 'no_such_motion'"),
    (["--controller", "no_such_law"], "invalid choice: 'no_such_law'"),
    (["--mode", "sometimes"], "invalid choice: 'sometimes'"),
    (["--duration", "-1"], "--duration must be positive"),
    (["--duration", "abc"], "invalid float value"),
    (["--plot", "x.png"], "--plot needs --bag"),
    (["--compress", "zstd"], "they need --bag"),
    (["--no-use-sim-time"], "they need --bag"),
    (["--bag", "b", "--compress", "lz4"], "invalid choice: 'lz4'"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle):
    r = launch(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    errors = [line for line in r.stderr.splitlines() if "error" in line]
    assert len(errors) == 1


def launch_in(cwd, *args, timeout=180):
    return subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()), *args],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _tree(root):
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("target, make", [
    ("out", lambda d: ((d / "out").mkdir(), (d / "out" / "thesis.tex").write_text("precious"))),
    ("out", lambda d: (d / "out").write_text("a plain file")),
    (".", lambda d: (d / "run_0.mcap").write_bytes(b"")),   # even when . looks like a bag
    ("..", lambda d: None),
], ids=["foreign-file", "plain-file", "dot", "parent"])
def test_overwrite_refuses_what_the_recorder_did_not_write(tmp_path, target, make):
    work = tmp_path / "work"
    work.mkdir()
    (work / "keep.txt").write_text("mine")
    make(work)
    before = _tree(tmp_path)
    r = launch_in(work, "--scenario", "step", "--duration", "0.1", "--bag", target, "--overwrite", timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "refusing to overwrite" in r.stderr and "Traceback" not in r.stdout + r.stderr
    assert len([line for line in r.stderr.splitlines() if "error" in line]) == 1
    assert "ROS_DOMAIN_ID" not in r.stdout, "refused before any node started"
    assert _tree(tmp_path) == before


def _files(tmp_path):
    """Bad input files for the up-front checks, made in ``tmp_path``; name -> path."""
    made = {}
    for name, text in {
        "kp.yaml": "joint_2_controller:\n  ros__parameters:\n    kp: -5.0\n",
        "broken.yaml": "joint_2_controller:\n  ros__parameters:\n    kp: [unclosed\n",
        "mixed.yaml": "joint_2_controller:\n  ros__parameters:\n    kp: [1, 'a']\n",
        "big.yaml": "name: big\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\npreamble: {duration: 0.2, amplitude: big}\n"
                    "segments: [{type: hold, duration: 0.8}]\n",
        "short.yaml": "name: short\nduration: 0.004\nstart: [0.0, 0.8, 0.6]\n"
                      "segments: [{type: hold, duration: 0.004}]\n",
        "far.yaml": "name: far\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\n"
                    "segments: [{type: quintic, duration: 1.0, to: [0.0, 0.8, 2.0]}]\n",
        "blank.yaml": "name: blank\ndescription: ' '\nduration: 1.0\nstart: [0.0, 0.8, 0.6]\n"
                      "segments: [{type: hold, duration: 1.0}]\n",
    }.items():
        (tmp_path / name).write_text(text)
        made[name.split(".")[0]] = str(tmp_path / name)
    (tmp_path / "latin1.yaml").write_bytes(b"name: caf\xe9\nduration: 1.0\n")
    made["latin1"] = str(tmp_path / "latin1.yaml")
    (tmp_path / "existing").mkdir()
    made["existing"] = str(tmp_path / "existing")
    made["nodir"] = str(tmp_path / "no" / "such" / "dir")
    return made


UP_FRONT = [
    (["--params-file", "{nodir}/p.yaml"], "parameter file {nodir}/p.yaml not found"),
    (["--params-file", "{kp}"], "kp"),
    (["--params-file", "{broken}"], "not valid YAML"),
    (["--params-file", "{mixed}"], "one type"),
    (["--scenario", "{big}"], "big.yaml: preamble amplitude"),
    (["--scenario", "{far}"], "joint_3 = 2 m is above its upper limit 1.27"),
    (["--scenario", "{latin1}"], "not UTF-8"),
    (["--scenario", "{blank}"], "blank.yaml: description must be a non-blank line of text"),
    (["--metrics-out", "{nodir}/m.json"], "--metrics-out {nodir}/m.json: folder {nodir} does not exist"),
    (["--bag", "{existing}", "--overwrite", "--plot", "{nodir}/p.png"], "--plot {nodir}/p.png: folder"),
    (["--bag", "{existing}"], "exists; pass --overwrite"),
    (["--supervisor", "rules", "--controller", "pid"], "no variant parameter"),
    (["--supervisor", "rules", "--controller", "computed_torque"], "no variant parameter"),
    (["--timeout", "nan"], "--timeout must be a positive number"),
    (["--timeout", "5", "--composed"], "--timeout does not apply to --composed"),
    (["--control-period", "0.003"], "whole multiple"),
    (["--duration", "7200"], "at most 3600"),
    (["--duration", "1e308"], "duration must be at most 3600 s"),   # an OverflowError traceback
    (["--duration", "0.004"], "at least one control period"),
    (["--scenario", "{short}"], "short.yaml: scenario short: duration 0.004 s is shorter than one control period"),
    (["--scenario", "unknown_load", "--duration", "0.3"],
     "--duration 0.3 ends unknown_load before grasp at 0.6 s; give a --duration of at least 0.6 s, or "
     "--drop-late-events to run it without that event"),
]


@pytest.mark.parametrize("args, needle", UP_FRONT, ids=[" ".join(a) for a, _ in UP_FRONT])
def test_bad_input_is_refused_before_any_node_starts(tmp_path, args, needle):
    files = _files(tmp_path)
    r = launch(*[a.format(**files) for a in args], "--quiet", timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle.format(**files) in r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "ROS_DOMAIN_ID" not in r.stdout, "refused before any node started"


def test_a_node_that_fails_is_reported_with_its_own_error_line(tmp_path):
    # Past the up-front checks (a graph_nodes caller such as a launch file skips them): the
    # simulator refuses a duration beyond its parameter range; its error line is the report.
    from arm_graph.launcher import NodeSpec, isolated_env, run_processes
    spec = NodeSpec("arm_sim", "stanford_arm_sim.sim_node", "arm_sim", ["-p", "duration:=7200.0", "-p", "required_subscribers:=0",
                                                             "-p", "required_command_publishers:=0"])
    code, error = run_processes([spec], isolated_env(fresh_domain()), timeout=60, quiet=True)
    assert code == 1
    assert error.startswith("node /arm_sim exited with code 2: ")
    assert "duration" in error and "7200" in error, error


@pytest.mark.parametrize("composed", [False, True])
def test_a_lockstep_run_finishes_and_reports_metrics(tmp_path, composed):
    out = tmp_path / "metrics.json"
    r = launch("--scenario", "step", "--duration", "0.3", "--quiet", "--metrics-out", str(out),
               *(["--composed"] if composed else []))
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads(out.read_text())
    assert m["status"] == "finished" and m["steps"] == 30
    assert m["rejected_commands"] == 0 and m["deadline_misses"] == 0
    assert "end effector: RMS" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def test_a_realtime_run_holds_the_clock_and_reports_misses_and_jitter(tmp_path):
    out = tmp_path / "metrics.json"
    r = launch("--scenario", "step", "--mode", "realtime", "--duration", "0.5", "--quiet", "--metrics-out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads(out.read_text())
    assert m["status"] == "finished" and m["steps"] == 50 and m["mode"] == "realtime"
    # Wall-clock paced: 50 periods of 10 ms cannot take less than ~0.49 s.
    assert m["wall_time"] >= 0.49
    assert m["deadline_misses"] >= 0 and m["period_jitter_p99"] >= 0
    assert "period jitter p99" in r.stdout


def test_no_node_outlives_a_killed_launcher(tmp_path):
    import os
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                             "--scenario", "composite", "--duration", "60", "--mode", "realtime"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    children = []
    deadline = time.monotonic() + 60
    while len(children) < 4 and time.monotonic() < deadline:   # three controllers and the simulator
        out = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout
        children = [int(p) for p in out.split()]
        time.sleep(0.2)
    assert len(children) >= 4, "the nodes did not start"
    proc.kill()
    proc.communicate()
    deadline = time.monotonic() + 20
    alive = children
    while alive and time.monotonic() < deadline:
        alive = [p for p in alive if os.path.exists(f"/proc/{p}") and
                 open(f"/proc/{p}/stat").read().split()[2] != "Z"]
        time.sleep(0.2)
    for p in alive:
        os.kill(p, signal.SIGKILL)
    assert not alive, f"nodes {alive} outlived the launcher"


def test_string_parameters_reach_the_nodes_as_text():
    # rcl reads `-p mode:=off` as the boolean false: --supervisor off must arrive as 'off'.
    import argparse

    from arm_graph.launcher import graph_nodes
    args = argparse.Namespace(controller="mrac2", params_file=None, control_period=0.01, bag=None, overwrite=False,
                              supervisor="off", mode="lockstep", scenario="composite", duration=None,
                              extra_subscribers=0)
    specs = {s.name: s for s in graph_nodes(args, "/tmp/m.json")}
    assert "mode:='off'" in specs["supervisor"].ros_args
    assert "scenario:=composite" in specs["arm_sim"].ros_args


@pytest.mark.parametrize("how", ["--isolated --domain-id", "--domain-id", "ROS_DOMAIN_ID"])
def test_a_domain_held_by_another_launch_is_refused(how):
    """Two graphs on one domain mix their messages: whether the domain is chosen with
    ``--domain-id`` (isolated or not) or comes from the shell's ROS_DOMAIN_ID, a domain another
    launch holds is refused before any node starts."""
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\n"
                               "from arm_graph.launcher import claim_domain\n"
                               "print(claim_domain(), flush=True)\n"
                               "sys.stdin.read()"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        taken = int(holder.stdout.readline())
        env = dict(os.environ, ROS_DOMAIN_ID=str(taken)) if how == "ROS_DOMAIN_ID" else None
        choice = [] if how == "ROS_DOMAIN_ID" else how.split() + [str(taken)]
        r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", *choice,
                            "--scenario", "step", "--duration", "0.1", "--quiet"],
                           capture_output=True, text=True, timeout=60, env=env)
    finally:
        holder.stdin.close()
        holder.wait(10)
    assert r.returncode == 2, r.stdout + r.stderr
    assert f"ROS_DOMAIN_ID {taken} is in use by another arm_launch or test" in r.stderr
    assert "Traceback" not in r.stderr and "ROS_DOMAIN_ID=" not in r.stdout


class _Started:
    """arm_launch in the background, realtime for a long time; waits until the run has started."""

    def __init__(self, *args, env=None):
        import threading

        self.proc = subprocess.Popen([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                                      "--scenario", "composite", "--mode", "realtime", "--duration", "60", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.lines, self.err = [], []
        self.started = threading.Event()
        # A node process's log reaches the launcher's stdout; a composed node's, its stderr.
        threading.Thread(target=self._read, args=(self.proc.stdout, self.lines), daemon=True).start()
        threading.Thread(target=self._read, args=(self.proc.stderr, self.err), daemon=True).start()
        assert self.started.wait(90), "the run did not start:\n" + "".join(self.lines + self.err)

    def _read(self, stream, lines):
        for line in stream:
            lines.append(line)
            if "starting the run" in line:
                self.started.set()

    def child(self, needle):

        out = subprocess.run(["pgrep", "-P", str(self.proc.pid)], capture_output=True, text=True).stdout
        for pid in map(int, out.split()):
            if needle in open(f"/proc/{pid}/cmdline").read().replace("\0", " "):
                return pid
        raise AssertionError(f"no child process of arm_launch runs {needle}")

    def wait(self, timeout):
        import time

        self.proc.wait(timeout)
        time.sleep(0.2)   # let the readers finish
        return self.proc.returncode, "".join(self.lines), "".join(self.err)


def test_after_a_node_dies_the_whole_graph_stops_within_seconds(tmp_path):
    import os
    import signal
    import time

    run = _Started("--bag", str(tmp_path / "bag"))
    os.kill(run.child("joint:=joint_2"), signal.SIGKILL)
    killed = time.monotonic()
    code, out, err = run.wait(60)
    stopped_after = time.monotonic() - killed
    assert code == 1, out + err
    assert "node /joint_2_controller was killed by SIGKILL before the run ended\n" in err, err
    # It was 11-20 s: the simulator waited 5 s per topic for the dead subscriber's acks.
    assert stopped_after < 8.0, f"{stopped_after:.1f} s to stop"
    from arm_graph.bag import read_metadata
    assert read_metadata(tmp_path / "bag")["message_count"] > 0, "the bag is closed"


def test_sigterm_says_why_it_stopped_and_cleans_up(tmp_path):
    import os
    import signal

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = _Started(env=dict(os.environ, TMPDIR=str(tmp)))
    run.proc.send_signal(signal.SIGTERM)
    code, out, err = run.wait(60)
    assert code == 128 + signal.SIGTERM
    assert "arm_launch: error: stopped by SIGTERM" in err, err
    assert "Traceback" not in out + err
    # Nothing is left in TMPDIR but the shared folder of domain locks (the run's temp folder
    # was once named tmpXXXX, so a check for arm_launch_* alone could not see it left behind).
    assert sorted(p.name for p in tmp.iterdir() if p.name != "nn_arm_control_domains") == []


def test_sigterm_to_a_composed_launch_says_why_it_stopped_and_cleans_up(tmp_path):
    """As the multi-process launcher: the composed one used to report 'the simulator wrote no
    metrics' (its nodes' runtime had taken the signal) and exit 1."""
    import os
    import signal

    from arm_graph.bag import bag_info, read_bag

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    bag = tmp_path / "bag"
    run = _Started("--composed", "--bag", str(bag), env=dict(os.environ, TMPDIR=str(tmp)))
    run.proc.send_signal(signal.SIGTERM)
    code, out, err = run.wait(60)
    assert code == 128 + signal.SIGTERM, out + err
    assert "arm_launch: error: stopped by SIGTERM" in err, err
    assert "wrote no metrics" not in err
    assert "Traceback" not in out + err
    assert [p.name for p in tmp.iterdir() if p.name.startswith("arm_launch_")] == []
    info = bag_info(bag)   # closed: metadata.yaml and the MCAP summary are written
    states = read_bag(bag)["/joint_states"]
    assert 0 < len(states) == info.topics["/joint_states"].message_count


def _ros_params(spec) -> dict:
    args = spec.ros_args
    return dict(b.split(":=", 1) for a, b in zip(args, args[1:]) if a == "-p")


@pytest.mark.parametrize("argv, commands, statuses, settled", [
    (["--controller", "pid"], "1", "0", None),
    (["--controller", "pid", "--bag", "b"], "2", "1", None),
    # /supervisor/settled: the three controllers and the simulator (in lockstep), the recorder.
    (["--controller", "mrac2", "--supervisor", "rules", "--bag", "b"], "2", "2", "5"),
    (["--controller", "mrac2", "--supervisor", "rules"], "1", "1", "4"),
    (["--controller", "mrac2", "--supervisor", "rules", "--mode", "realtime"], "1", "1", "0"),
])
def test_every_node_waits_for_the_subscribers_of_its_publishers(argv, commands, statuses, settled):
    """No ROS here: the counts the launcher hands the controllers and the supervisor (the
    simulator, the recorder, the supervisor as subscribers of what they publish), and who
    waits for the supervisor's signal (the controllers and the simulator of a lockstep run)."""
    from arm_graph.launcher import GraphOptions, graph_nodes, parse_args

    specs = graph_nodes(GraphOptions.from_args(parse_args(argv)), "metrics.json")
    ctrl = [_ros_params(s) for s in specs if s.module == "nn_controllers.controller_node"]
    assert len(ctrl) == 3
    for p in ctrl:
        assert (p["required_command_subscribers"], p["required_status_subscribers"]) == (commands, statuses)
        assert p["required_parameter_event_subscribers"] == ("1" if "--bag" in argv else "0")
        assert p["required_status_text_subscribers"] == ("1" if "--bag" in argv else "0")   # the recorder only
    sup = [_ros_params(s) for s in specs if s.module == "rule_supervisor.supervisor_node"]
    assert [p["required_subscribers"] for p in sup] == ([] if settled is None else [settled])
    assert [p["required_decision_subscribers"] for p in sup] == ([] if settled is None else
                                                                 ["1" if "--bag" in argv else "0"])
    gated = settled not in (None, "0")
    assert [p.get("wait_for_supervisor") for p in ctrl] == ["true" if gated else None] * 3
    sim = [_ros_params(s) for s in specs if s.module == "stanford_arm_sim.sim_node"][0]
    assert sim["wait_for_supervisor"] == ("true" if gated else "false")
    # /joint_states: the controllers and the recorder (no bundled decision unit reads the state);
    # /arm_status/values, sent only to matched readers: the recorder and the supervisor.
    recorded, supervised = int("--bag" in argv), int(settled is not None)
    assert (sim["required_subscribers"], sim["required_values_subscribers"]) == (str(3 + recorded),
                                                                               str(recorded + supervised))


def stuck_node(method: str, holding_the_gil: bool = False) -> str:
    """A node script whose ``method`` (``finish`` or ``destroy_node``) never returns; with
    ``holding_the_gil``, in a C call that keeps Python's lock (a mutex locked twice: no signal
    ends it), so no Python thread of the process runs again."""
    body = ("        libc = ctypes.PyDLL(None)      # PyDLL: the call keeps the GIL\n"
            "        mutex = ctypes.create_string_buffer(64)\n"
            "        libc.pthread_mutex_lock(mutex)\n"
            "        libc.pthread_mutex_lock(mutex)\n") if holding_the_gil else (
            "        while True:          # a teardown that never returns\n"
            "            time.sleep(0.05)\n")
    return f'''
import ctypes
import time

from rclpy.node import Node

from arm_interfaces.node_runtime import run


class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")
        self.get_logger().info("spinning")

    def {method}(self):
{body}


raise SystemExit(run(lambda: [Stuck()]))
'''


def _spinning(tmp_path, module: str, script: str):
    """The node script ``script``, started as the launcher starts a node (``Running``), once it spins."""
    import time

    from arm_graph.launcher import NodeSpec, Running
    from ros_harness import ros_env

    (tmp_path / f"{module}.py").write_text(script)
    env = dict(ros_env(fresh_domain()), PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    r = Running(NodeSpec("stuck", module, module), env, quiet=True)
    deadline = time.monotonic() + 60
    while not any("spinning" in line for line in r.tail) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert r.proc.poll() is None, r.tail
    return r


def test_a_node_that_does_not_stop_is_killed_and_the_report_says_where_it_was(tmp_path):
    from arm_graph.launcher import _exit_report, _stop_all

    r = _spinning(tmp_path, "stuck_node", stuck_node("finish"))
    codes = _stop_all([r], timeout=1.0)
    assert codes == {"stuck": -9}
    report = _exit_report(r, False)
    assert report.startswith("node /stuck did not stop on SIGINT and was killed; it was at File "), report
    assert "stuck_node.py" in report and "in finish" in report, report
    assert not r.teardown_hang      # stuck before its teardown: its run may not be complete


def test_a_node_hung_in_rclpys_teardown_holding_the_gil_is_killed_and_counted_as_finished(tmp_path):
    """A teardown that hangs in C holding the GIL outlasts the node's own guard (a Python timer):
    the launcher kills the node, reads from its main thread's stack that it hung in destroy_node,
    after the node had finished, and counts it so (its run was complete), with a warning."""
    from arm_graph.launcher import _exit_report, _stop_all
    from arm_interfaces.node_runtime import DESTROY_TIMEOUT_S

    r = _spinning(tmp_path, "gil_node", stuck_node("destroy_node", holding_the_gil=True))
    codes = _stop_all([r], timeout=DESTROY_TIMEOUT_S + 3.0)
    assert r.proc.returncode == -9, r.tail          # the guard could not fire: it was killed
    assert codes == {"stuck": 0} and r.teardown_hang, r.tail
    assert "gil_node.py" in r.stuck and "in destroy_node" in r.stuck, r.stuck
    assert "did not stop on SIGINT" in _exit_report(r, False)


def test_the_main_thread_is_the_last_one_a_faulthandler_dump_lists():
    from arm_graph.launcher import in_rclpy_teardown, main_thread_frames

    dump = ["Thread 0x00007f01 (most recent call first):",
            '  File "/usr/lib/python3.11/threading.py", line 331 in wait',
            '  File "/usr/lib/python3.11/threading.py", line 1399 in run', "",
            "Current thread 0x00007f02 (most recent call first):",
            '  File "/venv/rclpy/node.py", line 2300 in destroy_node',
            '  File "/work/arm_interfaces/node_runtime.py", line 160 in run']
    frames = main_thread_frames(dump)
    assert frames == [d.strip() for d in dump[5:]] and in_rclpy_teardown(frames)
    assert not in_rclpy_teardown(main_thread_frames(dump[:3]))
    assert main_thread_frames(['  File "x.py", line 1 in f']) == ['File "x.py", line 1 in f']


def test_a_node_process_whose_teardown_hangs_after_it_finished_exits_by_itself_with_its_code(tmp_path):
    """rclpy's destroy_node intermittently never returns after SIGINT (in destroying the type
    description service); the node's work is done then, so its process exits anyway, with its
    code and one line, before the launcher would kill it."""
    import time

    from arm_graph.launcher import STOP_TIMEOUT_S
    from arm_interfaces.node_runtime import DESTROY_TIMEOUT_S
    from ros_harness import NodeProcess, node_processes, ros_env

    (tmp_path / "teardown_node.py").write_text(stuck_node("destroy_node"))
    env = dict(ros_env(fresh_domain()), PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    with node_processes() as procs:
        node = NodeProcess("teardown_node", [], env)
        procs.append(node)
        seen = ""
        deadline = time.monotonic() + 60
        while "spinning" not in seen and time.monotonic() < deadline:
            seen += node.proc.stdout.readline()
        assert "spinning" in seen, seen
        code = node.stop(timeout=60)    # SIGINT; an AssertionError if it has not ended by itself
    out = seen + node.output
    assert code == 0, out
    assert f"warning: rclpy's teardown (destroy_node) did not return within {DESTROY_TIMEOUT_S:g} s" in out, out
    assert "Traceback" not in out
    assert DESTROY_TIMEOUT_S + 2.0 < STOP_TIMEOUT_S   # finish()'s 2 s of acknowledgements, then the teardown
