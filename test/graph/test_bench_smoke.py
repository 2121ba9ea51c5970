"""``make bench`` still works: every measurement of arm_graph.bench at tiny sizes.

Smoke only - sane, positive numbers and a complete report - never a timing
assertion (the benchmark itself is not part of the suite).
"""
import json
import math

import pytest

from arm_graph import bench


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


def test_domains_are_distinct_and_outside_the_test_range():
    d = bench.pick_domains(4)
    assert len(set(d)) == 4 and all(215 <= x <= 232 for x in d)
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
    for key, composed in (("lockstep", False), ("lockstep_composed", True)):
        r = res[key]
        assert r["status"] == "finished" and r["composed"] is composed and r["mode"] == "lockstep"
        assert r["steps"] == 10 and positive(r["steps_per_second"]) and positive(r["pingpong_ratio"])
        domains.add(r["domain_id"])
    rt = res["realtime"]
    assert rt["status"] == "finished" and rt["mode"] == "realtime" and rt["steps"] == 30
    assert rt["deadline_misses"] >= 0 and rt["period_jitter_p99"] >= 0
    domains.add(rt["domain_id"])
    sj = res["sleep_jitter"]
    assert sj["wakeups"] == 10 and sj["jitter_p99"] >= 0 and sj["jitter_max"] >= sj["jitter_p99"]
    if "ping_pong_events" in res:
        assert positive(res["ping_pong_events"]["round_trips_per_second"])
        domains.add(res["ping_pong_events"]["domain_id"])
    assert len(domains) == 4 + ("ping_pong_events" in res)
    assert res["table"] == table.strip()


def test_dynamical_network_iterations():
    r = bench.dynamical_network(passes=1)
    assert r["solves"] == 2 * 398 and 0 <= r["failures"] < r["solves"]
    assert 1 <= r["iterations_median"] <= r["iterations_p99"] <= r["iterations_max"]
    assert positive(r["us_per_eval"]) and positive(r["us_per_lms_step"])
    assert "equilibrium iterations per solve" in bench.markdown(_minimal_result(r))


def _minimal_result(dn):
    """The markdown of a result holding only the keys markdown() always reads, plus the network row."""
    loop = {"realtime_factor": 1.0, "us_per_step": 1.0, "runs": 1, "scenario": "s", "steps": 1,
            "us_per_step_min": 1.0, "floor_ratio": 1.0, "floor_ratio_cpu": 1.0, "floor_ratio_min": 1.0}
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
