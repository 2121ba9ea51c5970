"""bench_jit: the numba kernel is made from the loop's own frozen solve and held to it bit for bit.

numba is a bench-only extra, so the translation is tested here without it: compiled by an
identity "njit", the translated kernel is plain Python, and with the drop-in solver around it
it must give what the loop's Python kernel gives, solve by solve and over a whole run.
"""
import math

import pytest

from arm_graph import bench_jit


def identity(f):
    return f


@pytest.fixture(scope="module")
def recorded():
    return bench_jit._record_solves(bench_jit._controllers())


def test_the_translated_kernel_gives_every_solve_of_a_run_bit_for_bit(recorded):
    nets = bench_jit._nets(bench_jit._controllers())
    assert sorted(label for label, *_ in nets) == sorted(recorded) and len(nets) == 6
    for label, _, _, net in nets:
        solve, _ = bench_jit.numba_solver(net, identity)
        calls = recorded[label]
        assert len(calls) > 300
        assert bench_jit._compare(net, solve.kernel, calls) == 0, label
        # Refused inputs (out of the clip, not finite) come out as the Python kernel's None.
        z, u = calls[0]
        for bad in (1e9, math.nan, -math.inf):
            wrong = (bad,) + z[1:]
            assert bench_jit._compare(net, solve.kernel, [(wrong, u)]) == 0
            assert solve.kernel(wrong, u, net._k, net.config.tol, net.config.max_iter)[0] == 0


def test_the_comparison_sees_a_kernel_that_differs_in_the_last_bit(recorded):
    label, _, _, net = bench_jit._nets(bench_jit._controllers())[0]
    solve, _ = bench_jit.numba_solver(net, identity)

    def off_by_an_ulp(*args):
        code, y, u, g, d, it = solve.kernel(*args)
        return code, math.nextafter(y, math.inf), u, g, d, it
    assert bench_jit._compare(net, off_by_an_ulp, recorded[label]) == len(recorded[label])


def test_a_whole_run_with_the_translated_solves_equals_the_loops_own():
    python, _ = bench_jit._run(bench_jit._controllers())
    controllers = bench_jit._controllers()
    for _, ident, which, net in bench_jit._nets(controllers):
        setattr(ident, f"_solve_{which}", bench_jit.numba_solver(net, identity)[0])
    translated, _ = bench_jit._run(controllers)
    assert bench_jit._logs_equal(python, translated)
    # And the check can fail: one command changed in its last bit.
    translated.command[5, 0] = math.nextafter(translated.command[5, 0], math.inf)
    assert not bench_jit._logs_equal(python, translated)


def test_the_probe_or_its_missing_extra():
    try:
        import numba  # noqa: F401
    except ImportError:
        res = bench_jit.measure(seconds=0.01, passes=1)
        assert res == {"error": bench_jit.MISSING}
        assert bench_jit.markdown(res) == f"bench_jit: {bench_jit.MISSING}"
        return
    res = bench_jit.measure(seconds=0.01, passes=1)
    assert all(r["differ"] == 0 and r["fma"] == 0 for r in res["nets"]) and res["loop"]["logs_equal"]
    table = bench_jit.markdown(res)
    assert "| joint 3 NN_b | 3 x 9 |" in table and "logs equal bit for bit | | yes |" in table
