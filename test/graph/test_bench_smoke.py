"""``make bench`` still works: every measurement of arm_graph.bench at tiny sizes.

Smoke only - sane, positive numbers and a complete report - never a timing
assertion (the benchmark itself is not part of the suite).
"""
import json
import math
import time

import numpy as np
import pytest

from arm_graph import bench, bench_floor, bench_goals, bench_messages, bench_peer, bench_profile


def positive(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


@pytest.fixture(scope="module")
def loop():
    return bench.inprocess_loop(seconds=0.01)


def test_inprocess_loop_and_its_floors(loop):
    assert loop["runs"] >= 1 and loop["steps"] == 360 * loop["runs"]
    assert positive(loop["realtime_factor"]) and positive(loop["us_per_step"])
    inputs = bench.trajectory_inputs(loop["_log"])
    assert len(inputs) == 360 and all(len(x) == 3 for x in inputs[0])
    few = inputs[:20]
    floor = bench.aba_floor(few, loop["substeps"], seconds=0.005)
    assert floor["aba_per_step"] == 4 * loop["substeps"] == 16
    assert positive(floor["us_per_aba"]) and floor["us_per_step"] == pytest.approx(16 * floor["us_per_aba"])
    for fn in (bench.integrator_only, bench.naive_rk4):
        r = fn(few, loop["substeps"], loop["integration_step"], seconds=0.005)
        assert positive(r["us_per_step"])
    # The loop's runs took turns with floor passes: a closed-loop step does more than its bare ABA calls.
    assert loop["floor_pairs"] == loop["runs"] >= 5 and positive(loop["floor_us_per_step"])
    assert loop["floor_ratio"] > 1.0 and loop["floor_ratio_cpu"] > 1.0 and loop["floor_ratio_min"] > 1.0


def test_naive_rk4_integrates_the_same_system(loop):
    """The comparison RK4 is a real integrator of the same ODE: it agrees with rk4_hold to rounding."""
    import numpy as np

    from stanford_arm_sim.arm import StanfordArm
    from stanford_arm_sim.integrator import rk4_hold

    q, v, tau = bench.trajectory_inputs(loop["_log"])[100]
    arm = StanfordArm()
    want = rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4)
    got = bench.naive_rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4)
    np.testing.assert_allclose(np.concatenate(got), np.concatenate(want), rtol=1e-12, atol=1e-12)


def test_every_registered_controller_is_timed():
    from nn_controllers.registry import controller_names

    res = bench.controller_update_times(steps=5)
    assert sorted(res) == controller_names()
    for name, r in res.items():
        assert "error" not in r, (name, r)
        assert r["calls"] >= 5 * r["controllers"]
        assert positive(r["us_per_call"]) and positive(r["us_per_joint"]) and positive(r["us_per_sample"])
        assert r["controllers"] * r["joints_per_controller"] == 3


def test_a_failing_controller_is_reported_not_raised():
    res = bench.controller_update_times(steps=5, names=["no_such_law"])
    assert "error" in res["no_such_law"]


def test_domains_are_distinct_and_outside_the_test_range(tmp_path):
    """Four claimed, then held while their process runs: a second benchmark on the machine draws only
    among the other 14 of the 18, never one of these (two graphs on one domain mix their messages).
    On a lock folder of its own (TMPDIR), so that what the other test workers hold does not count."""
    import os
    import subprocess
    import sys

    grab = ("from arm_graph import bench\ngot = []\nfor _ in range(18):\n    try:\n"
            "        got += bench.pick_domains(1)\n    except RuntimeError:\n        break\nprint(*got)")
    first = ("import subprocess, sys\nfrom arm_graph import bench\nprint(*bench.pick_domains(4))\n"
             f"r = subprocess.run([sys.executable, '-c', {grab!r}], capture_output=True, text=True, timeout=120)\n"
             "print(r.stdout.strip())\nsys.stderr.write(r.stderr)\nsys.exit(r.returncode)")
    r = subprocess.run([sys.executable, "-c", first], capture_output=True, text=True, timeout=240,
                       env=dict(os.environ, TMPDIR=str(tmp_path)))
    assert r.returncode == 0, r.stderr
    mine, other = ([int(x) for x in line.split()] for line in r.stdout.splitlines())
    assert len(set(mine)) == 4 and all(215 <= x <= 232 for x in mine)
    assert len(set(other)) == len(other) == 14 and all(215 <= x <= 232 for x in other)
    assert not set(other) & set(mine)
    assert bench.pick_domains(3, base=40) == [40, 41, 42]
    env = bench.ros_env(217)
    assert env["ROS_DOMAIN_ID"] == "217" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_sleep_jitter_is_measured():
    r = bench.sleep_jitter(seconds=0.05, period=0.01)
    assert r["wakeups"] == 5 and 0 <= r["jitter_p50"] <= r["jitter_p99"] <= r["jitter_max"]


def test_sizes_scale():
    full, quick = bench.sizes(1.0), bench.sizes(1 / 6)
    assert full["realtime_duration"] == 60.0 and quick["realtime_duration"] == 10.0
    assert full["pingpong_exchanges"] == 2000
    assert quick["lockstep_duration"] < full["lockstep_duration"]


@pytest.mark.ros   # runs the graph over DDS (`make stress`)
def test_whole_benchmark_at_tiny_scale(tmp_path, capsys):
    """main(): ping-pong, lockstep (multi-process and composed) and realtime at a tiny size; JSON and table."""
    out = tmp_path / "bench.json"
    assert bench.main(["--scale", "0.005", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| measurement | value |" in table and "| pid |" in table
    assert "| measure | now | goal | met |" in table and "load average at the start" in table
    res = json.loads(out.read_text())
    assert positive(res["in_process"]["realtime_factor"]) and positive(res["in_process"]["floor_ratio"])
    assert positive(res["naive_rk4"]["floor_ratio"])
    for key in ("in_process_vsc", "in_process_vsc_nn", "in_process_vsc_all_nn"):
        assert res[key]["controller"] == "vsc" and positive(res[key]["realtime_factor"])
    assert "error" not in res["controllers"]["vsc (adaptive, NN_p)"]
    assert "error" not in res["controllers"]["vsc (adaptive, NN_a/NN_b + NN_p)"]
    assert positive(res["vsc_training"]["total_s"]) and positive(res["vsc_training"]["id_s"])
    assert "NN_p training" in table and "NN_a, NN_b training" in table
    pp = res["ping_pong"]
    assert pp["exchanges"] == 10 and positive(pp["round_trips_per_second"])
    domains = {pp["domain_id"]}
    for key, composed, bag in (("lockstep", False, False), ("lockstep_recorded", False, True),
                               ("lockstep_composed", True, False)):
        r = res[key]
        assert r["status"] == "finished" and r["composed"] is composed and r["mode"] == "lockstep"
        assert r["bag"] is bag
        assert r["steps"] == 10 and positive(r["steps_per_second"]) and positive(r["round_trips_per_second"])
        assert r["pingpong_ratio"] == r["steps_per_second"] / r["round_trips_per_second"]
        assert len(r["rounds"]) == res["sizes"]["graph_rounds"] == 1
        domains.add(r["domain_id"])
    assert len(res["messages"]) == 6
    for label, c in res["messages"].items():
        assert c["wire_bytes"] > 0 and all(positive(c[k]) for k in ("one_process_us", "two_processes_us")), label
    # Every goal row of issue 25 is in the table with a number (the MuJoCo peer needs the bench-only extra).
    rows = {r[0]: r for r in bench_goals.goal_rows(res)}
    assert len(rows) == 14
    for label, (_, now, goal, met) in rows.items():
        if label == "the plant's RK4 step" and "error" in res["mujoco_peer"]:
            assert "requirements-bench.txt" in now and met == "-"
        else:
            assert now[0].isdigit() or now.startswith("keeps "), (label, now)
            assert (met in ("yes", "**no**") or met.startswith("**no** (the wire's floor is ")
                    or met.startswith("bound by the wire (")), (label, met)
            assert goal in table and now in table
    rt = res["realtime"]
    assert rt["status"] == "finished" and rt["mode"] == "realtime" and rt["steps"] == 30
    assert rt["deadline_misses"] >= 0 and rt["period_jitter_p99"] >= 0
    domains.add(rt["domain_id"])
    sj = res["sleep_jitter"]
    assert sj["wakeups"] == 10 and sj["jitter_p99"] >= 0 and sj["jitter_max"] >= sj["jitter_p99"]
    if "ping_pong_events" in res:
        assert positive(res["ping_pong_events"]["round_trips_per_second"])
        domains.add(res["ping_pong_events"]["domain_id"])
    domains |= {res["lockstep_mrac"]["domain_id"], res["lockstep_supervised"]["domain_id"]}
    # Every lockstep row has its floor: the same messages between bare rclpy nodes, on a domain of its own.
    for key in ("lockstep", "lockstep_recorded", "lockstep_composed", "lockstep_mrac", "lockstep_supervised"):
        r, f = res[key], res[key]["floor"]
        assert f["steps"] == 10 and positive(f["steps_per_second"]) and positive(r["floor_share"])
        assert (f["composed"], f["recorded"], f["supervised"], f["controller"]) == \
            (r["composed"], r["bag"], bool(r["supervisor"]), r["controller"])
        assert f"the wire's floor under `{key}`" in table
        domains.add(f["domain_id"])
    ways = res["lockstep_supervised"]["traffic_floor_ratios"]
    assert set(ways) == set(bench_floor.SUPERVISED_TRAFFIC) and all(positive(x) for x in ways.values())
    assert "the wire's floor of each way to supervise" in table
    assert len(domains) == 12 + ("ping_pong_events" in res)
    assert res["table"] == table.strip()


def test_each_graph_row_is_measured_against_the_round_trip_of_its_own_window(monkeypatch):
    """A machine that slows down through the bench: each ratio is taken within one window, each row
    is its median round, and the supervised row is a fraction of the MRAC row of the same round."""
    clock = iter(range(1, 1000))
    speed = {}

    def fake_ping_pong(domain_id, exchanges, warmup):
        speed["now"] = 1000.0 / next(clock)   # each window slower than the one before
        return {"round_trips_per_second": speed["now"], "domain_id": domain_id}

    def fake_graph_run(dom, mode, composed, duration, controller="pid", supervisor=None, bag=False):
        share = {(False, False, None): 0.5, (False, True, None): 0.3, (True, False, None): 1.5}
        k = (composed, bag, None if controller == "pid" else controller)
        ratio = share.get(k, 0.45 if supervisor is None else 0.45 * 0.6)
        return {"steps_per_second": ratio * speed["now"], "controller": controller, "composed": composed,
                "bag": bag, "supervisor": supervisor, "domain_id": dom}

    def fake_floor_run(dom, steps, controller, composed=False, supervised=False, recorded=False, traffic="graph"):
        share = ({"graph": 0.55, "one_message": 0.7, "serial": 0.6, "least": 0.65, "with_simulator": 0.75}[traffic]
                 if supervised else 1.0)
        return {"steps_per_second": speed["now"] * share, "domain_id": dom}

    monkeypatch.setattr(bench, "ping_pong", fake_ping_pong)
    monkeypatch.setattr(bench, "graph_run", fake_graph_run)
    monkeypatch.setattr(bench.bench_floor, "floor_run", fake_floor_run)
    s = dict(bench.sizes(1.0), graph_rounds=3)
    res = bench.graph_rows(s, 215, range(216, 221), range(221, 226), progress=lambda *_: None)
    assert [key for key, *_ in bench.GRAPH_ROWS] == list(res)
    for key, want in (("lockstep", 0.5), ("lockstep_recorded", 0.3), ("lockstep_composed", 1.5),
                      ("lockstep_mrac", 0.45)):
        r = res[key]
        assert len(r["rounds"]) == 3 and all(x["pingpong_ratio"] == pytest.approx(want) for x in r["rounds"])
        assert r["pingpong_ratio"] == pytest.approx(want)
        # The middle round of three, by its own window's round trip and floor.
        assert r["round_trips_per_second"] == r["rounds"][1]["round_trips_per_second"]
        assert r["floor_share"] == pytest.approx(want)
    sup = res["lockstep_supervised"]
    # Each round's supervised graph runs one window after its MRAC graph, on a slower machine: in round i it
    # keeps 0.6 (5i + 4) / (5i + 5); the middle round's is the row.
    assert sup["unsupervised_ratio"] == pytest.approx(0.6 * 9 / 10) and sup["median_of"] == "unsupervised_ratio"
    assert all(x["unsupervised_ratio"] < 0.6 for x in sup["rounds"])
    # The other ways to supervise run in the supervised row's window, after its own floor: in round i
    # they keep 0.7, 0.6, 0.65 and 0.75 times (5i + 4) / (5i + 5) of the MRAC floor, the graph's own floor
    # 0.55 (5i + 4) / (5i + 5). Each way's ratio is the median of its rounds'.
    assert sup["traffic_floor_ratios"] == pytest.approx({"graph": 0.55 * 9 / 10, "one_message": 0.7 * 9 / 10,
                                                         "serial": 0.6 * 9 / 10, "least": 0.65 * 9 / 10,
                                                         "with_simulator": 0.75 * 9 / 10})
    assert all(set(x["traffic_floor_ratios"]) == set(bench_floor.SUPERVISED_TRAFFIC) for x in sup["rounds"])
    rows = {label: (now, met) for label, now, _, met in bench_goals.goal_rows(res)}
    assert rows["three MRAC joints + rule supervisor"][0].startswith("keeps 0.54 of the MRAC graph's rate, the "
                                                                     "median of 3 rounds (")
    assert rows["three MRAC joints + rule supervisor"][0].endswith(
        f"(its floor keeps {sup['floor_unsupervised_ratio']:.2f} of the MRAC floor's; of the other ways to supervise, the best "
        f"floor keeps {sup['traffic_floor_ratios']['with_simulator']:.2f})")
    now, met = rows["lockstep graph, separate processes, without the recorder"]
    assert "= 0.50x a round trip" in now and "the median of 3 rounds (0.50x, 0.50x, 0.50x)" in now
    assert met == "**no** (the wire's floor is 50% of its time)"


def test_dynamical_network_iterations():
    r = bench.dynamical_network(passes=1)
    assert r["solves"] == 2 * 398 and 0 <= r["failures"] < r["solves"]
    assert 1 <= r["iterations_median"] <= r["iterations_p99"] <= r["iterations_max"]
    assert positive(r["us_per_eval"]) and positive(r["us_per_lms_step"])
    assert "equilibrium iterations per solve" in bench.markdown(_minimal_result(r))


def _minimal_result(dn):
    """The markdown of a result holding only the keys markdown() always reads, plus the network row."""
    loop = {"realtime_factor": 1.0, "us_per_step": 1.0, "runs": 1, "scenario": "s", "steps": 1,
            "us_per_step_min": 1.0, "floor_ratio": 1.0, "floor_ratio_cpu": 1.0, "floor_ratio_min": 1.0,
            "floor_pairs": 5, "floor_ratio_apart": 1.0, "floor_us_per_step": 1.0}
    floor = {"us_per_aba": 1.0, "aba_per_step": 1, "us_per_step": 1.0}
    integ = {"floor_ratio": 1.0, "us_per_step": 1.0, "floor_ratio_cpu": 1.0}
    return {"in_process": loop, "aba_floor": floor, "integrator_only": integ, "naive_rk4": integ,
            "dynamical_network": dn}


def test_dnn_measurements():
    it = bench.dnn_equilibrium_iterations("step")
    assert it["status"] == "finished" and it["solves"] == 2 * 3 * 120
    assert 1 <= it["median"] <= it["p99"] <= it["max"]
    tr = bench.train_dnn_time(passes=1)
    assert tr["passes"] == 1 and positive(tr["seconds"])
    rows = bench.dnn_rows({"in_process_dnn": {"realtime_factor": 150.0, "us_per_step": 66.0},
                           "dnn_iterations": it, "train_dnn": tr})
    assert [r[0] for r in rows] == ["in-process loop with three dnn joints, multiple of real time",
                                    "dnn equilibrium iterations per solve", "arm_train_dnn, whole regeneration"]


def test_whole_runs_with_their_set_up():
    r = bench_goals.whole_runs(runs=1, scenario="step")
    assert sorted(r) == sorted(label for label, _, _ in bench_goals.WHOLE_RUNS)
    for w in r.values():
        assert w["runs"] == 1 and len(w["times"]) == 2
        assert positive(w["realtime_factor"]) and positive(w["first_run_seconds"])
        assert w["simulated_seconds"] == pytest.approx(1.2) and w["steps"] == 120
        assert "floor_ratio" not in w


def test_whole_runs_by_turns_with_their_floor():
    """A floor pass beside each run: the ratio of the run's time per step to the floor's, and the floor's
    time per step, each the median over the runs after the first; the goal row says what host 100x needs."""
    passes = []

    def floor():
        passes.append(1)
        return 0.002, 0.002       # a pass of 4 steps' floor: 500 us a step
    r = bench_goals.whole_runs(runs=2, scenario="step", floor=floor, floor_steps=4)
    assert len(passes) == 3 * len(bench_goals.WHOLE_RUNS)
    for w in r.values():
        assert w["floor_us_per_step"] == pytest.approx(500.0)
        assert w["floor_ratio"] == pytest.approx(float(np.median(w["times"][1:])) / 120 / 500e-6)
    rows = {label: now for label, now, _, _ in bench_goals.goal_rows({"whole_runs": r})}
    pid = rows["a whole in-process run of the composite task, set-up included: pid"]
    limit = 1e6 * 0.01 / 100 / r["pid"]["floor_ratio"]
    assert (f"x the bare-ABA floor timed by turns with it, 500.0 us a step: 100x needs a host whose floor is at "
            f"most {limit:.1f} us a step)") in pid


def test_goal_rows_name_what_is_missing():
    rows = bench_goals.goal_rows({"machine": {"loadavg_start": [1.0, 2.0, 3.0], "nproc": 2}})
    assert len(rows) == 14 and all(now.startswith("not measured") and met == "-" for _, now, _, met in rows)
    assert "load average at the start 1.00 / 2.00 / 3.00" in bench_goals.markdown({"machine": {
        "loadavg_start": [1.0, 2.0, 3.0], "nproc": 2}})


def test_the_machine_row_says_how_much_time_the_hypervisor_stole():
    start = bench.cpu_times()
    assert start is not None and len(start) == 8 and all(t >= 0 for t in start)
    time.sleep(0.05)   # five ticks of each CPU's clock, at the kernel's 100 ticks a second
    end = bench.cpu_times()
    assert all(b >= a for a, b in zip(start, end)) and sum(end) > sum(start)
    assert 0.0 <= bench.steal_share(start, end) <= 1.0
    # 40 of the 200 ticks between these two readings were stolen.
    assert bench.steal_share([100, 0, 50, 800, 0, 0, 0, 10], [200, 0, 80, 830, 0, 0, 0, 50]) == pytest.approx(0.2)
    assert bench.steal_share(None, end) is None and bench.steal_share(end, end) is None
    m = {"machine": {"loadavg_start": [0.3, 0.2, 0.1], "nproc": 2, "steal_share": 0.2}}
    assert "steal 20.0 % of the CPUs' time during the run" in bench_goals.markdown(m)


def test_the_graphs_messages_and_their_wire_sizes():
    from rclpy.serialization import deserialize_message, serialize_message

    msgs = bench_messages.sample_messages(k=5)
    assert len(msgs) == 6
    for msg in msgs.values():   # real messages: each survives the wire unchanged
        assert deserialize_message(serialize_message(msg), type(msg)) == msg
    numbers = msgs["/arm_status/values (std_msgs/Float64MultiArray)"]
    assert list(numbers.data) == [5.0, 1.0, 0.0]    # sample 5, power on, no load
    # The controller's numbers: the sample, its command, the MRAC record (9 fields) in order.
    values = msgs["controller values (std_msgs/Float64MultiArray)"]
    assert len(values.data) == 11 and values.data[0] == 5.0 and not values.layout.dim
    ser = bench_messages.serialization(msgs, repeats=3)
    assert ser["/clock (rosgraph_msgs/Clock)"]["wire_bytes"] < ser["/joint_states (sensor_msgs/JointState)"][
        "wire_bytes"] < ser["/reference (trajectory_msgs/JointTrajectory, 2 points)"]["wire_bytes"]
    # Eleven float64 and a few headers: lighter than a joint state (the text it replaces was 394 bytes).
    assert ser["controller values (std_msgs/Float64MultiArray)"]["wire_bytes"] < ser[
        "/joint_states (sensor_msgs/JointState)"]["wire_bytes"]
    assert all(positive(c["serialize_us"]) and positive(c["deserialize_us"]) for c in ser.values())
    # The state, the commands and the numbers, which the nodes write and read with their own codec, and only those.
    own = {label for label, c in ser.items() if "nodes_read_us" in c}
    assert own == {"/joint_states (sensor_msgs/JointState)", "/joint_commands (sensor_msgs/JointState, one joint)",
                   "/arm_status/values (std_msgs/Float64MultiArray)", "controller values (std_msgs/Float64MultiArray)"}
    assert all(positive(ser[label]["nodes_write_us"]) and positive(ser[label]["nodes_read_us"]) for label in own)


def test_each_node_s_own_work_per_sample_is_timed():
    """bench_node_step: the simulator, two laws' controllers, the supervisor and the recorder, their
    per-sample callbacks called directly, warm and with the caches evicted before each message; every
    sample steps the node (the simulator reaches the last one, the supervisor settles every sample,
    the recorder writes every message), else the bench raises."""
    from ros_harness import fresh_domain

    from arm_graph import bench_node_step

    got = bench_node_step.measure(samples=20, passes=1, domain_id=fresh_domain(), evict_mib=1)
    assert list(got) == ["arm_sim", "controller (pid)", "controller (mrac2)", "supervisor (rules, three mrac2 joints)",
                         "bag_recorder (a pid graph's sample, on simulated time)"]
    assert all(0 < us[side] < 1e6 for us in got.values() for side in ("warm", "cold"))
    table = bench_node_step.markdown(got, 20, 1, 1)
    assert "| arm_sim |" in table and "1 MiB written before each message" in table
    alone = bench_node_step.measure(samples=5, passes=1, domain_id=fresh_domain(), evict_mib=0)
    assert all(list(us) == ["warm"] for us in alone.values())


def test_the_mujoco_peer_or_its_missing_extra(loop):
    """With the bench-only extra MuJoCo reads the project's URDF into the plant's dynamics (the same qacc
    and RK4 step to rounding); without it the peer is reported as missing, not raised."""
    few = bench.trajectory_inputs(loop["_log"])[:20]
    try:
        import mujoco  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError):
            bench_peer.rk4_peer(few, seconds=0.005)
        return
    r = bench_peer.rk4_peer(few, seconds=0.005)
    assert all(positive(r[k]) for k in ("plant_us_per_rk4_step", "mujoco_us_per_rk4_step", "ratio",
                                        "plant_us_one_step", "mujoco_us_one_step", "ratio_one_step"))
    assert r["substeps"] == 4 and r["pairs"] >= 5 and r["pairs_one_step"] >= 5
    ag = r["agreement"]
    assert ag["states"] == 20 and ag["qacc_max_rel_diff"] < 1e-9 and ag["rk4_step_max_abs_diff"] < 1e-9
    assert ag["substeps"] == 4 and ag["period_max_abs_diff"] < 1e-9


def test_profile_parsing():
    raw = ("process 1:\"python\";main (a/b.py:3);publish (rclpy/publisher.py:90) 30\n"
           "process 1:\"python\";main (a/b.py:3);step (c.py:7) 10\n"
           "process 1:\"python\";main (a/b.py:4);step (c.py:8);aba (d.py:1) 10\n")
    samples, self_c, total_c = bench_profile.parse_raw(raw)
    assert samples == 50
    assert self_c == {"publish (rclpy/publisher.py)": 30, "step (c.py)": 10, "aba (d.py)": 10}
    assert total_c["main (a/b.py)"] == 50 and total_c["step (c.py)"] == 20
    text = bench_profile.markdown({"arm_sim": {"pid": 7, "samples": samples, "rate": 10, "seconds": 10,
                                               "self": self_c.most_common(), "total": total_c.most_common()}})
    assert "| `publish (rclpy/publisher.py)` | 60.0% | 60.0% |" in text and "| `step (c.py)` | 20.0% | 40.0% |" in text


def test_the_profile_waits_for_the_run_to_start_not_for_a_fixed_time():
    """The profile begins once arm_sim says it started the run, however long the start-up took."""
    import subprocess
    import sys

    from stanford_arm_sim import sim_node

    assert bench_profile.RUN_STARTED is sim_node.RUN_STARTED   # the line the simulator logs
    slow = subprocess.Popen([sys.executable, "-c", "import time\nprint('[arm_sim] starting up', flush=True)\n"
                             "time.sleep(1.5)\n"
                             f"print('[arm_sim] [INFO] [1.0] [arm_sim]: {bench_profile.RUN_STARTED}', flush=True)"],
                            stdout=subprocess.PIPE, text=True)
    watch = bench_profile.RunWatch(slow.stdout)
    assert not watch.started.is_set()
    watch.wait_started(60)
    assert slow.wait(60) == 0 and "starting up" in watch.output()
    # A graph that fails at start-up is reported as its output ends, not after the timeout.
    failed = subprocess.Popen([sys.executable, "-c", "print('[arm_sim] error: no graph')"], stdout=subprocess.PIPE,
                              text=True)
    with pytest.raises(RuntimeError, match="output ended before its run started; its last output:\n.*no graph"):
        bench_profile.RunWatch(failed.stdout).wait_started(600)
    failed.wait(60)
    hung = subprocess.Popen([sys.executable, "-c", "import time\nprint('[arm_sim] waiting', flush=True)\n"
                             "time.sleep(30)"], stdout=subprocess.PIPE, text=True)
    watch = bench_profile.RunWatch(hung.stdout)
    deadline = time.monotonic() + 60
    while not watch.tail and time.monotonic() < deadline:   # its first line is in before the wait begins
        time.sleep(0.05)
    with pytest.raises(RuntimeError, match="did not start its run within 0.5 s; its last output:\n.*waiting"):
        watch.wait_started(0.5)
    hung.kill()
    hung.wait(60)


@pytest.mark.parametrize("module, args, says", [
    ("arm_graph.bench_profile", ["--seconds", "0"], "--seconds must be at least 1"),
    ("arm_graph.bench_profile", ["--domain-id", "300"], "--domain-id must be in 0..232"),
    ("arm_graph.bench_messages", ["--repeats", "0"], "--repeats must be at least 1"),
    ("arm_graph.bench_messages", ["--domain-id", "-1"], "--domain-id must be in 0..232"),
    ("arm_graph.bench_floor", ["--steps", "0"], "--steps must be at least 1"),
    ("arm_graph.bench_node_step", ["--passes", "0"], "--samples and --passes must be at least 1"),
    ("arm_graph.bench_node_step", ["--evict-mib", "-1"], "--evict-mib must be at least 0"),
    ("arm_graph.bench_node_step", ["--domain-id", "233"], "--domain-id must be in 0..232"),
    ("arm_graph.bench_floor", ["--domain-id", "233"], "--domain-id must be in 0..232"),
    ("arm_graph.bench_floor", ["--traffic", "serial"], "--traffic serial is a way to supervise: it needs --supervised"),
    ("arm_graph.bench_jit", ["--passes", "0"], "--seconds must be positive and --passes at least 1")])
def test_the_bench_tools_refuse_bad_input_in_one_line(module, args, says):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr and r.stdout == ""
