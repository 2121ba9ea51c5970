"""bench_jit: the compiled frozen solve held to the Python kernel on a run's own solves, and its report."""
import math

import pytest

from arm_graph import bench_jit


@pytest.fixture(scope="module")
def recorded():
    return bench_jit._record_solves(bench_jit._controllers())


def test_every_solve_of_a_run_is_the_python_kernels_bit_for_bit(recorded):
    nets = bench_jit._nets(bench_jit._controllers())
    assert sorted(label for label, *_ in nets) == sorted(recorded) and len(nets) == 6
    for label, _, _, net in nets:
        calls = recorded[label]
        assert len(calls) > 300
        assert bench_jit.differing(net, net.frozen_solver(), net.output_floats, calls) == 0, label
        # Refused inputs (out of the clip, not finite) take the general path alike.
        z, u = calls[0]
        wrong = [((bad,) + z[1:], u) for bad in (1e9, math.nan, -math.inf)]
        assert bench_jit.differing(net, net.frozen_solver(), net.output_floats, wrong) == 0


def test_the_comparison_sees_an_answer_or_a_state_that_differs_in_the_last_bit(recorded):
    label, _, _, net = bench_jit._nets(bench_jit._controllers())[0]
    calls = recorded[label]

    def off_by_an_ulp(z, eq):
        return math.nextafter(net.output_floats(z, eq), math.inf)

    def state_off(z, eq):
        y = net.output_floats(z, eq)
        eq.iterations += 1
        return y
    assert bench_jit.differing(net, net.frozen_solver(), off_by_an_ulp, calls) == len(calls)
    assert bench_jit.differing(net, net.frozen_solver(), state_off, calls) == len(calls)


def test_a_whole_run_with_the_python_solves_equals_the_compiled_run():
    compiled, _ = bench_jit._run(bench_jit._controllers())
    with bench_jit.python_frozen_solves():
        controllers = bench_jit._controllers()
        assert all(getattr(ident, f"_solve_{which}") == net.output_floats
                   for _, ident, which, net in bench_jit._nets(controllers))
        python, _ = bench_jit._run(controllers)
    assert bench_jit.logs_equal(compiled, python)
    # And the check can fail: one command changed in its last bit.
    python.command[5, 0] = math.nextafter(python.command[5, 0], math.inf)
    assert not bench_jit.logs_equal(compiled, python)


def test_the_dnn_runs_with_the_python_kernels_inside_the_patch_only():
    with bench_jit.python_frozen_solves():
        cs = bench_jit._controllers("dnn")
    nets = [n for c in cs for n in (c.model.phi_net, c.model.psi_net)]
    assert len(nets) == 6 and all(n._solve == n.net.output_floats for n in nets)
    cs = bench_jit._controllers("dnn")
    assert not any(n._solve == n.net.output_floats for c in cs for n in (c.model.phi_net, c.model.psi_net))


def test_the_dispatched_solves_call_numbas_dispatcher_and_the_others_its_entry_point(recorded):
    label, _, _, net = bench_jit._nets(bench_jit._controllers())[0]
    with bench_jit.dispatched_frozen_solves():
        dispatched = net.frozen_solver()
    assert bench_jit.solve_kind(dispatched, net) == "dispatched"
    assert bench_jit.solve_kind(net.frozen_solver(), net) == "numba"
    assert bench_jit.solve_kind(net.output_floats, net) == "python"
    assert bench_jit.differing(net, dispatched, net.output_floats, recorded[label]) == 0


@pytest.mark.parametrize("family", ["vsc", "dnn"])
def test_each_kind_of_run_by_turns_solves_its_own_way(family):
    """by_turns checks after each run that its nets solved as the kind says (the dnn law builds its nets
    anew at each reset, so a patch around the build alone would leave its runs on the entry point)."""
    r = bench_jit.by_turns(0.001, family)
    assert r["runs"] == 1 and r["logs_equal"]
    for patch, kind in ((bench_jit.python_frozen_solves, "python"), (bench_jit.dispatched_frozen_solves, "dispatched")):
        with patch():
            controllers = bench_jit._controllers(family)
        bench_jit._run(controllers)
        assert bench_jit.solve_kinds(controllers, family) == ({kind} if family == "vsc" else {"numba"})


@pytest.mark.slow
def test_the_report_with_a_cold_and_a_warm_start():
    res = bench_jit.measure(seconds=0.01, passes=1)
    assert all(r["differ"] == 0 for r in res["nets"])
    assert res["loops"]["vsc"]["logs_equal"] and res["loops"]["dnn"]["logs_equal"]
    # Four kernels (2 or 3 nodes, 9 or 18 inputs): compiled into the empty cache, loaded from the other.
    assert (res["cold"]["hits"], res["cold"]["misses"]) == (0, 4)
    assert res["warm"]["misses"] == 0 and res["warm"]["hits"] == 4
    # All of it while the six solvers were built and timed, none before.
    assert res["cold"]["nets"] == res["warm"]["nets"] == 6 and res["cold"]["before"] == res["warm"]["before"] == 0
    # The plant's RK4 stage: one kernel, compiled into its empty cache, loaded from the other.
    assert (res["plant_cold"]["hits"], res["plant_cold"]["misses"]) == (0, 1)
    assert (res["plant_warm"]["hits"], res["plant_warm"]["misses"]) == (1, 0)
    table = bench_jit.markdown(res)
    assert "| joint 3 NN_b | 3 x 9 |" in table
    assert table.count("| the runs' logs equal the Python kernels' bit for bit | | yes | |") == 2
    assert "| in-process loop, three dnn joints" in table
    assert "| an empty cache (once per machine and source) |" in table and " | 0 / 4 |" in table
    assert "| a fresh process, before its first plant step | import numba (s) | the plant's RK4 stage (s) |" in table
    assert " | 0 / 1 |" in table and " | 1 / 0 |" in table
