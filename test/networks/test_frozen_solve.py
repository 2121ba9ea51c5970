"""The frozen nets' compiled solve: every outcome bit for bit the Python kernel's, no FMA, cached on disk."""
import math

import machine_code
import numpy as np
import pytest

from arm_networks import frozen_solve
from arm_networks.dynamical import INPUT_CLIP, DynamicalConfig, DynamicalNetwork, _solve_kernel

SIZES = [(1, 1), (1, 4), (2, 3), (2, 9), (3, 2), (3, 18)]     # (hidden, inputs); NN_a/NN_b are 2-3 x 9-18


def _net(n, m, rng, w_scale, **cfg):
    return DynamicalNetwork(DynamicalConfig(m, n, **cfg), rng.uniform(-1, 1, n),
                            w_scale * rng.uniform(-1, 1, (n, n)), rng.uniform(-1, 1, (n, m)))


def _bits(x):
    """A value compared by its bits: floats by their bytes, tuples item by item."""
    if isinstance(x, tuple):
        return tuple(_bits(v) for v in x)
    return np.float64(x).tobytes() if isinstance(x, float) else x


def _python(net, z, u):
    """The Python kernel's answer in the compiled kernel's form ``(code, y, u, g, d, it)``, the state
    written on the fast path read back (None where the kernel gives no value)."""
    cfg = net.config
    solve = _solve_kernel(cfg.n_hidden, cfg.n_inputs, cfg.sigmoid, cfg.output)(net._f, net._k, net._s, cfg.tol,
                                                                              cfg.max_iter)
    eq = net.equilibrium()
    eq._u = u
    wabs = sum(abs(w) for row in net._W for w in row)
    r = solve(net._W, net._B, net._c, z, eq, wabs)
    if r is None:
        return frozen_solve.REFUSED, None, None, None, None, 0
    if isinstance(r, float):
        return frozen_solve.STABLE, r, eq._u, eq._g, None, eq.iterations
    if r[0] is None:
        return frozen_solve.NOT_CONVERGED, None, None, None, None, r[3]
    return frozen_solve.UNDECIDED, r[2], r[0], r[1], r[4], r[3]


def _compiled(kern, net, z, u):
    cfg = net.config
    P = frozen_solve.pack(net._W, net._B, net._c, net._k, net._s, cfg.tol, INPUT_CLIP)
    code, y, un, g, d, it = kern(z, u, P, frozen_solve.mode_of(cfg.sigmoid, cfg.output), cfg.max_iter)
    if code in (frozen_solve.REFUSED, frozen_solve.NOT_CONVERGED):
        return code, None, None, None, None, it
    return code, y, un, g, (d if code == frozen_solve.UNDECIDED else None), it


def _cases(seed=0, per_net=12):
    """Nets of every size, both sigmoids and both read-outs, weights from contractive to wild, with
    inputs inside, beyond the clip and not finite: every outcome occurs (checked below)."""
    rng = np.random.default_rng(seed)
    # Near u = 0 with g' about 1, row 0's disc reaches past 1 and every column's stays left of it.
    for sigmoid, gain in (("bipolar", 2.0), ("atan", math.pi / 2)):
        net = DynamicalNetwork(DynamicalConfig(2, 3, sigmoid=sigmoid, gain=gain), [1.0, 0.5, -0.5],
                               [[0, .6, .6], [0, -.5, 0], [0, 0, -.5]], [[0.01, 0.0], [0.0, 0.01], [0.01, 0.01]])
        yield net, (0.1, -0.2), (0.0, 0.0, 0.0)
    for trial, (n, m) in enumerate(SIZES * 8):
        sigmoid = ("atan", "bipolar")[trial % 2]
        output = ("sigmoid", "state")[(trial // 2) % 2]
        net = _net(n, m, rng, float(rng.choice([0.005, 0.05, 1.0, 30.0])), sigmoid=sigmoid, output=output,
                   max_iter=int(rng.choice([3, 500])))
        for k in range(per_net):
            z = tuple(rng.normal(0, float(rng.choice([0.01, 1.0, 5.0])), m).tolist())
            if k == 3:
                z = (INPUT_CLIP * 2,) + z[1:]
            elif k == 4:
                z = z[:-1] + (math.nan,)
            u = tuple(rng.normal(0, float(rng.choice([0.0, 1.0, 100.0])), n).tolist())
            yield net, z, u


def _discs(net, u) -> tuple[bool, bool]:
    """Gershgorin's verdicts at ``u`` by rows and by columns, from their definition."""
    W, n = net._W, len(u)
    d = net._derivative(u, net._f, net._k, net._s)
    x = [[W[i][j] * d[j] for j in range(n)] for i in range(n)]
    rows = all(x[i][i] + sum(abs(x[i][j]) for j in range(n) if j != i) < 1.0 for i in range(n))
    columns = all(x[j][j] + sum(abs(x[i][j]) for i in range(n) if i != j) < 1.0 for j in range(n))
    return rows, columns


def _entry(z, u, P, mode, cap):
    """The kernel as the frozen solver calls it: through its entry point for the sizes, undispatched."""
    return frozen_solve.entry(len(z), len(u))(z, u, P, mode, cap)


def test_every_outcome_is_the_python_kernels_bit_for_bit():
    seen, discs = set(), set()
    for net, z, u in _cases():
        want = _python(net, z, u)
        assert _bits(_compiled(_entry, net, z, u)) == _bits(want), (net.config, z, u)
        seen.add(want[0])
        if want[0] in (frozen_solve.STABLE, frozen_solve.UNDECIDED):
            discs.add(_discs(net, want[2]))
    assert seen == {frozen_solve.REFUSED, frozen_solve.NOT_CONVERGED, frozen_solve.STABLE, frozen_solve.UNDECIDED}
    # Stable by rows, by the columns alone, and by neither (the eigenvalues decide).
    assert {(True, True), (False, True), (False, False)} <= discs


def test_the_uncompiled_kernel_is_the_same_function():
    """``_solve`` runs as plain Python too (what a reader can step through): the same answers."""
    for net, z, u in _cases(seed=1, per_net=4):
        assert _bits(_compiled(frozen_solve._solve, net, z, u)) == _bits(_python(net, z, u))


def test_the_comparison_sees_one_ulp():
    net, z, u = next(c for c in _cases() if _python(*c)[0] == frozen_solve.STABLE)
    code, y, *rest = _python(net, z, u)
    assert _bits((code, math.nextafter(y, math.inf), *rest)) != _bits(_python(net, z, u))


def test_no_product_is_fused_into_its_sum():
    """An FMA rounds once where Python rounds twice: none may be in the machine code (compiled as the
    cached kernel is, but kept in memory: numba cannot show the code of a kernel it loaded from the
    disk). The counter's control, ``a * b + c`` with fastmath, finds one on a CPU that has FMA."""
    kern = frozen_solve.compile_kernel(cache=False)
    for net, z, u in _cases(per_net=1):
        _compiled(kern, net, z, u)             # compiles every signature the cases use
    assert len(kern.signatures) >= len(SIZES)
    assert machine_code.count(kern, machine_code.MULTIPLY) > 10 * len(kern.signatures)     # the code is there to read
    assert machine_code.count(kern, machine_code.FMA) == 0
    assert machine_code.fma_control() != 0     # None: a CPU without FMA, where nothing can be fused


def test_the_entry_point_takes_only_its_types_and_answers_as_the_dispatcher():
    """Without numba's dispatch nothing retypes a call. A list, a tuple of another length or a
    non-number is refused: TypeError, or numba's ValueError for a longer tuple (the frozen solver
    converts them or says why, below). Numbers are taken as their floats."""
    net = _net(2, 3, np.random.default_rng(2), 0.1)
    cfg = net.config
    P = frozen_solve.pack(net._W, net._B, net._c, net._k, net._s, cfg.tol, INPUT_CLIP)
    args = (frozen_solve.mode_of(cfg.sigmoid, cfg.output), cfg.max_iter)
    call = frozen_solve.entry(3, 2)
    z, u = (0.1, -0.2, 0.3), (0.0, 0.0)
    assert _bits(call(z, u, P, *args)) == _bits(frozen_solve.kernel()(z, u, P, *args))
    assert _bits(call((1, np.float32(-0.5), 0.3), u, P, *args)) == _bits(call((1.0, -0.5, 0.3), u, P, *args))
    for bad_z, bad_u in ((list(z), u), (z[:2], u), (z + (0.0,), u), (("a",) + z[1:], u), (z, (0.0,))):
        with pytest.raises((TypeError, ValueError)):       # numba: ValueError for a longer tuple
            call(bad_z, bad_u, P, *args)


def test_the_frozen_solver_refuses_an_input_of_the_wrong_length():
    net = _net(2, 3, np.random.default_rng(0), 0.1)
    solve = net.frozen_solver()
    eq = net.equilibrium()
    for z in ((0.1, 0.2), (0.1, 0.2, 0.3, 0.4)):
        with pytest.raises(ValueError, match="z must have 3 entries"):
            solve(z, eq)
    with pytest.raises(ValueError, match="eq be of this net's 2 nodes, got 3 and 3"):
        solve((0.1, 0.2, 0.3), _net(3, 3, np.random.default_rng(0), 0.1).equilibrium())
    assert eq.solves == 0
    assert math.isfinite(solve((0.1, 0.2, 0.3), eq)) and eq.solves == 1


def test_the_frozen_solver_takes_other_sequences_of_numbers_as_their_floats():
    """Its callers pass tuples of floats; a list, an array or a tuple with an int in it is converted (numba
    would type it otherwise), with the same answer, and a non-number is refused."""
    net = _net(2, 3, np.random.default_rng(1), 0.1)
    solve = net.frozen_solver()
    want = net.output_floats((1.0, 0.2, 0.3), net.equilibrium()).hex()
    for z in ((1, 0.2, 0.3), [1, 0.2, 0.3], np.array([1.0, 0.2, 0.3]), (np.float32(1.0), 0.2, 0.3)):
        assert solve(z, net.equilibrium()).hex() == want, z
    with pytest.raises(ValueError, match="could not convert"):
        solve(("a", 0.2, 0.3), net.equilibrium())


def test_a_kernel_numba_cannot_cache_is_compiled_in_memory(monkeypatch):
    """Where numba finds no writable place for its cache it refuses ``cache=True`` ("no locator
    available"): the kernel is then compiled in memory, with the same answers."""
    from numba.core.dispatcher import Dispatcher

    def no_locator(self):
        raise RuntimeError(f"cannot cache function {self.py_func.__name__!r}: no locator available for file")
    monkeypatch.setattr(Dispatcher, "enable_caching", no_locator)
    kern = frozen_solve.compile_kernel(cache=True)
    assert kern._cache.__class__.__name__ == "NullCache"
    for net, z, u in list(_cases(per_net=2))[:6]:
        assert _bits(_compiled(kern, net, z, u)) == _bits(_python(net, z, u))


@pytest.mark.slow
def test_a_second_process_loads_the_kernel_from_the_disk_cache(tmp_path):
    """numba caches the kernel on disk (NUMBA_CACHE_DIR here, beside the module by default): the
    first process compiles it, the next loads it."""
    probe = ("from arm_networks import frozen_solve\n"
             "P = frozen_solve.pack(((0.1,),), ((0.5, 0.5),), (1.0,), 1.0, 1.0, 1e-10, 1e6)\n"
             "k = frozen_solve.kernel()\n"
             "k((0.1, 0.2), (0.0,), P, 0, 100)\n")
    assert machine_code.fresh_process_cache_counts(probe, tmp_path) == (0, 1)
    assert machine_code.fresh_process_cache_counts(probe, tmp_path) == (1, 0)
