"""The dynamical network of Sec. 4.2: equilibrium solver, W = 0 vs the MLP, gradient, LMS, serialization."""
import json
import math

import numpy as np
import pytest

from arm_networks.dynamical import (RELAX_MAX_STEPS, DynamicalConfig, DynamicalNetwork, Equilibrium, LmsConfig,
                                               _relax_source, lms_step)
from arm_networks.mlp import Mlp


def _net(n=3, m=2, seed=0, w_scale=0.3, **cfg):
    rng = np.random.default_rng(seed)
    return DynamicalNetwork(DynamicalConfig(m, n, **cfg), rng.uniform(-1, 1, n),
                            w_scale * rng.uniform(-1, 1, (n, n)), rng.uniform(-1, 1, (n, m)))


def _residual(net, eq):
    return np.max(np.abs(eq.u - net.W @ net.g(eq.u) - net.B @ eq.z))


# -- the solver ----------------------------------------------------------------------------
def test_converges_on_contractive_W():
    """|W| max g' < 1 makes the map a contraction: it converges from anywhere, to the stable equilibrium."""
    net = _net(w_scale=0.8 / (3 * 40.0))          # max g' = (2/pi) 20 pi = 40 at the default gain
    eq = net.equilibrium(u0=[5.0, -5.0, 0.3])
    rng = np.random.default_rng(1)
    for z in rng.uniform(-1, 1, (50, 2)):
        assert net.relax(z, eq)
        assert eq.converged and 1 <= eq.iterations < net.config.max_iter
        assert _residual(net, eq) < 1e-9
        J = net.W * net.g_prime(eq.u)[None, :]       # W D
        assert max(abs(np.linalg.eigvals(J))) < 1   # stable for the map, hence for (4.2)
    assert eq.failures == 0 and eq.solves == 50


def test_converges_in_the_saturated_region_with_W_identity():
    """Example 4.1's start (W = B = I): the equilibria are saturated (|u| ~ 1) and found in a few iterations."""
    net = DynamicalNetwork.identity(DynamicalConfig(2, 2), c=[0.1, 0.1])
    eq = net.equilibrium()
    for z in np.linspace(-0.5, 0.5, 21):
        assert net.relax([z, -z], eq)
        assert _residual(net, eq) < 1e-9
        assert np.all(net.g_prime(eq.u) < 0.1)      # saturated: g'(0) = 40 at the default gain
    assert eq.max_iterations <= 10


def _hurwitz(net, u):
    return float(np.max(np.linalg.eigvals(net.jacobian(u)).real)) < 0


def _oscillator():
    """W = [[1, -1], [1, 1]], z = 0: the only equilibrium u = 0 is unstable (J = -I + 40 W), the
    trajectories of (4.2) go round a limit cycle: no stable equilibrium is reachable."""
    return DynamicalNetwork(DynamicalConfig(2, 2), [1.0, 2.0], [[1.0, -1.0], [1.0, 1.0]], np.eye(2))


def test_finds_the_stable_equilibrium_where_the_spectral_radius_is_above_one():
    """W = -2 I, z = 0: u = 0 is the only equilibrium and it is stable (J = -81 I), but the spectral
    radius of W D is 80, so the fixed-point iteration falls into a 2-cycle; the relaxation along (4.2)
    reaches it. (The old solver reported this solve as failed.)"""
    net = DynamicalNetwork(DynamicalConfig(2, 2), [1.0, 2.0], -2.0 * np.eye(2), np.eye(2))
    eq = net.equilibrium()
    assert net.relax([10.0, -10.0], eq)             # saturated: g' ~ 1e-4, the fast path
    assert eq.dynamics_solves == 0 and eq.steps == 0
    y = net.output([0.0, 0.0], eq)
    assert eq.converged and eq.failures == 0 and eq.dynamics_solves == 1 and eq.steps > 0
    assert eq.iterations == net.config.max_iter     # the fast path was tried first, to its cap
    assert np.max(np.abs(eq.u)) < 1e-9 and _residual(net, eq) < 1e-9
    assert max(abs(np.linalg.eigvals(net.W * net.g_prime(eq.u)[None, :]))) > 1   # spectral radius 80
    assert _hurwitz(net, eq.u) and y == pytest.approx(net.c @ eq.u)


def test_finds_a_stable_equilibrium_with_a_large_spectral_radius_off_the_origin():
    """A non-symmetric W with an equilibrium in the steep part of g (as Example 4.4's, radius up to 16)."""
    net = DynamicalNetwork(DynamicalConfig(2, 2), [1.0, -1.0], [[-1.5, 0.5], [0.2, -2.0]], np.eye(2))
    eq = net.equilibrium(u0=[1.0, 1.0])
    z = [0.02, -0.03]
    assert net.relax(z, eq)
    assert eq.dynamics_solves == 1 and _residual(net, eq) < 1e-9 and _hurwitz(net, eq.u)
    assert max(abs(np.linalg.eigvals(net.W * net.g_prime(eq.u)[None, :]))) > 1


def test_an_unstable_equilibrium_at_the_start_is_not_returned_as_converged():
    """W = I, z = 0 from u = 0 (Example 4.4's first sample): u = 0 is an equilibrium with J = 39 I.
    The fixed point stops there at once (the old solver returned it as converged); the dynamics rest
    there too, so the solve fails and is recorded. A start 1e-6 away relaxes to a stable one."""
    net = DynamicalNetwork(DynamicalConfig(2, 2), [1.0, 2.0], np.eye(2), np.eye(2))
    eq = net.equilibrium()
    y = net.output([0.0, 0.0], eq)
    assert not eq.converged and eq.failures == 1 and eq.unstable_rejected == 1
    assert eq.failure_reasons == {"unstable equilibrium": 1}
    rec = eq.failure_log[0]
    assert rec["solve"] == 1 and rec["reason"] == "unstable equilibrium" and rec["z"] == [0.0, 0.0]
    assert np.array_equal(eq.u, [0.0, 0.0]) and y == 0.0    # the fallback: the initial state
    assert max(np.linalg.eigvals(net.jacobian(eq.u)).real) == pytest.approx(39.0)
    near = net.equilibrium(u0=[1e-6, -1e-6])
    assert net.relax([0.0, 0.0], near) and _hurwitz(net, near.u) and np.min(np.abs(near.u)) > 0.5


def test_reports_failure_where_no_stable_equilibrium_is_reachable_and_keeps_the_last_good_one():
    net = _oscillator()
    eq = net.equilibrium()
    assert net.relax([10.0, 10.0], eq)              # saturated: a stable equilibrium
    good = eq.u
    y = net.output([0.0, 0.0], eq)
    assert not eq.converged and eq.failures == 1 and math.isfinite(y)
    assert np.array_equal(eq.u, good) and y == pytest.approx(net.c @ good)
    rec = eq.failure_log[-1]
    assert rec["reason"] == "not settled" and 0 < rec["steps"] <= RELAX_MAX_STEPS and rec["start"] == good.tolist()
    u, info = net.relax_dynamics([0.0, 0.0], good)
    assert u is None and info["reason"] == "not settled"
    assert net.relax([10.0, 10.0], eq) and eq.converged and eq.failures == 1


@pytest.mark.parametrize("seed", range(6))
def test_fixed_point_and_relaxation_agree_where_both_reach_the_same_equilibrium(seed):
    """Same start, same input: the fast path's point and the relaxation's are the same equilibrium
    within the solver's tolerance (the residual test sum|F| <= tol (1 + sum|u|), and the distance)."""
    net = _net(n=3, m=2, seed=seed, w_scale=0.3)
    net.W = net.W + np.eye(3)                         # near Example 4.1's W = I: bistable nodes, saturated
    rng = np.random.default_rng(10 + seed)
    eq = net.equilibrium(u0=rng.uniform(-1, 1, 3))
    agreed = 0
    for z in rng.uniform(-0.5, 0.5, (10, 2)):
        start = eq.u
        assert net.relax(z, eq)
        if eq.steps or eq.unstable_rejected:        # this solve needed the relaxation: nothing to compare
            continue
        u, info = net.relax_dynamics(z, start)
        assert info["reason"] is None and _hurwitz(net, u)
        if np.max(np.abs(u - eq.u)) < 1e-3:         # the same equilibrium (the other case is not the claim)
            scale = net.config.tol * (1.0 + np.sum(np.abs(eq.u)))
            assert np.sum(np.abs(u - eq.u)) <= scale, (u, eq.u)
            agreed += 1
    assert agreed >= 5


def test_the_solver_is_deterministic_through_the_relaxation():
    """Same weights, inputs and start: the same bits, including solves done by the relaxation."""
    def run():
        net = DynamicalNetwork(DynamicalConfig(2, 2), [1.0, -1.0], [[-1.5, 0.5], [0.2, -2.0]], np.eye(2))
        eq = net.equilibrium(u0=[1.0, 1.0])
        Z = np.random.default_rng(11).uniform(-0.05, 0.05, (40, 2))
        return net.outputs(Z, eq).tobytes(), eq.u.tobytes(), eq.dynamics_solves
    a, b = run(), run()
    assert a == b and a[2] > 0


def test_gradient_at_a_relaxation_equilibrium_matches_finite_differences():
    """Spectral radius of W D above 1: the adjoint fixed point diverges, the linear solve gives it."""
    net = DynamicalNetwork(DynamicalConfig(2, 2, tol=1e-14), [1.0, -1.0], [[-1.5, 0.5], [0.2, -2.0]],
                           np.eye(2))
    z = np.array([0.02, -0.03])
    start = net.equilibrium(u0=[1.0, 1.0])
    grad = net.gradient(z, start.copy())
    assert grad["converged"]
    _check_against_finite_differences(net, z, start, grad, h=1e-7, atol=1e-7)


def test_non_finite_input_fails_without_a_non_finite_state():
    net = _net(gain=2.0)
    eq = net.equilibrium()
    assert net.relax([0.1, 0.2], eq)
    good = eq.u
    for bad in ([math.nan, 0.0], [math.inf, 0.0], [0.0, -math.inf]):
        y = net.output(bad, eq)
        assert not eq.converged and np.array_equal(eq.u, good) and math.isfinite(y)
    assert eq.failures == 3
    # Huge finite inputs are clipped to 1e6 (as the MLP's), so the output stays finite.
    y = net.output([1e308, -1e308], eq)
    assert eq.converged and math.isfinite(y) and y == net.output([1e6, -1e6], net.equilibrium(eq.u))


def test_kernel_is_the_fixed_point_iteration():
    """The unrolled kernel equals a plain numpy iteration step for step."""
    net = _net(n=3, m=4, w_scale=0.01)
    z = np.array([0.3, -0.2, 0.1, 0.05])
    u = np.zeros(3)
    for _ in range(200):
        new = net.W @ net.g(u) + net.B @ z
        if np.sum(np.abs(new - u)) <= net.config.tol * (1 + np.sum(np.abs(new))):
            u = new
            break
        u = new
    eq = net.equilibrium()
    assert net.relax(z, eq)
    np.testing.assert_allclose(eq.u, u, rtol=1e-14, atol=1e-15)
    assert "for it in range(1, cap + 1):" in _relax_source(3, 4)


# -- W = 0 ---------------------------------------------------------------------------------
def test_W_zero_is_the_static_mlp():
    """(4.6): with W = 0 and the output read through g, the net is the 3-layer MLP (bias-free)."""
    rng = np.random.default_rng(2)
    n, m = 4, 3
    B, c = rng.uniform(-2, 2, (n, m)), rng.uniform(-2, 2, n)
    net = DynamicalNetwork(DynamicalConfig(m, n, gain=1.0, sigmoid="bipolar", output="sigmoid"),
                           c, np.zeros((n, n)), B)
    mlp = Mlp((m, n, 1), [B, c[None, :]], [np.zeros(n), np.zeros(1)])
    Z = rng.uniform(-3, 3, (100, m))
    y_dyn = net.outputs(Z)
    y_mlp = mlp.forward(Z)[:, 0]
    np.testing.assert_allclose(y_dyn, y_mlp, rtol=1e-13, atol=1e-15)
    # ... and not with W != 0 (the comparison can fail).
    net.W = 0.5 * np.eye(n)
    assert np.max(np.abs(net.outputs(Z) - y_mlp)) > 1e-2


def test_W_zero_with_the_state_output_is_linear():
    """The scan's (4.3) reading y = c^T u*: W = 0 leaves the linear map c^T B z (docs/decisions.md)."""
    net = _net(n=3, m=2)
    net.W = np.zeros((3, 3))
    Z = np.random.default_rng(3).uniform(-1, 1, (20, 2))
    np.testing.assert_allclose(net.outputs(Z), Z @ (net.B.T @ net.c), rtol=1e-13, atol=1e-15)


# -- gradient ------------------------------------------------------------------------------
@pytest.mark.parametrize("sigmoid, output, gain", [("atan", "state", 2.0), ("atan", "sigmoid", 2.0),
                                                   ("bipolar", "sigmoid", 1.0), ("atan", "state", 20 * math.pi)])
def test_gradient_matches_finite_differences(sigmoid, output, gain):
    w_scale = 0.3 if gain < 10 else 0.005       # a contractive W with g' not negligible: D W^T matters
    net = _net(n=3, m=2, seed=4, w_scale=w_scale, sigmoid=sigmoid, output=output, gain=gain, tol=1e-14)
    z = np.array([0.004, -0.003]) if gain > 10 else np.array([0.4, -0.3])
    start = net.equilibrium()
    grad = net.gradient(z, start.copy())
    assert grad["converged"]
    _check_against_finite_differences(net, z, start, grad, h=1e-6, atol=1e-8)
    # The adjoint is (I - W D)^-T a, obtained without an inverse; the saturated form drops D W^T.
    eq = start.copy()
    net.relax(z, eq)
    D = net.g_prime(eq.u)
    a = net.c if output == "state" else D * net.c
    lam, ok = net.hidden_sensitivity(eq)
    assert ok
    np.testing.assert_allclose(lam, np.linalg.solve((np.eye(3) - net.W * D[None, :]).T, a), rtol=1e-10)
    sat, _ = net.hidden_sensitivity(eq, "saturated")
    assert np.max(np.abs(sat - lam)) > 1e-3 * np.max(np.abs(lam))


# -- LMS -----------------------------------------------------------------------------------
@pytest.mark.parametrize("hidden_error", ["adjoint", "saturated"])
def test_one_lms_step_reduces_the_error_on_a_fixed_sample(hidden_error):
    net = _net(n=3, m=2, seed=5, w_scale=0.3, gain=2.0)
    z, y_d = np.array([0.5, -0.2]), 1.5
    start = net.equilibrium()
    before = y_d - net.output(z, start.copy())
    eq = start.copy()
    c0, W0, B0 = net.c.copy(), net.W.copy(), net.B.copy()
    err = lms_step(net, eq, z, y_d, LmsConfig(0.2, 0.2, 0.2, hidden_error=hidden_error))
    assert err == before
    assert not (np.array_equal(net.c, c0) or np.array_equal(net.W, W0) or np.array_equal(net.B, B0))
    after = y_d - net.output(z, start.copy())
    assert abs(after) < abs(before)
    if hidden_error == "adjoint":   # the exact gradient: the change is the first-order prediction
        g = _net(n=3, m=2, seed=5, w_scale=0.3, gain=2.0).gradient(z, start.copy())
        predicted = 0.2 * before * sum(float(np.sum(g[k] ** 2)) for k in ("c", "W", "B"))
        assert before - after == pytest.approx(predicted, rel=0.1)


def test_lms_step_sizes_select_what_learns():
    net = _net(n=2, m=2, seed=6, gain=2.0)
    W0, B0 = net.W.copy(), net.B.copy()
    eq = net.equilibrium()
    lms_step(net, eq, [0.3, 0.1], 2.0, LmsConfig(0.5, 0.0, 0.0))
    assert np.array_equal(net.W, W0) and np.array_equal(net.B, B0)


def test_lms_learns_nothing_at_an_unconverged_equilibrium():
    net = _oscillator()
    eq = net.equilibrium(u0=[0.5, 0.5])
    c0 = net.c.copy()
    err = lms_step(net, eq, [0.0, 0.0], 1.0, LmsConfig(0.5, 0.5, 0.5))
    assert not eq.converged and math.isfinite(err) and np.array_equal(net.c, c0)


# -- serialization -------------------------------------------------------------------------
def test_serialization_round_trips_exactly(tmp_path):
    net = _net(n=3, m=4, seed=7, output="sigmoid", gain=17.3, tol=1e-12, max_iter=57)
    net.c = [1 / 3, math.pi, -1e-300]
    net.provenance = {"data": "example 4.1, gain 0.5", "seed": 3, "passes": 85, "mu": [0.5, 0.5, 0.0]}
    back = DynamicalNetwork.from_dict(json.loads(json.dumps(net.to_dict())))
    assert back == net
    for name in ("c", "W", "B"):
        assert getattr(back, name).tobytes() == getattr(net, name).tobytes()
    path = tmp_path / "net.json"
    net.save(path)
    loaded = DynamicalNetwork.load(path)
    assert loaded == net and loaded.provenance["passes"] == 85
    Z = np.random.default_rng(8).uniform(-1, 1, (30, 4))
    assert loaded.outputs(Z).tobytes() == net.outputs(Z).tobytes()
    path.write_text(path.read_text())               # same text, same file: saving is deterministic
    net.save(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_from_dict_refuses_other_data():
    d = _net().to_dict()
    with pytest.raises(ValueError, match="not an"):
        DynamicalNetwork.from_dict({**d, "format": "nn_arm_control.mlp"})
    with pytest.raises(ValueError, match="shape"):
        DynamicalNetwork.from_dict({**d, "W": [[1.0, 2.0]]})
    with pytest.raises(ValueError, match="finite"):
        DynamicalNetwork.from_dict({**d, "c": [math.nan, 0.0, 0.0]})
    with pytest.raises(ValueError, match="malformed"):
        DynamicalNetwork.from_dict({k: v for k, v in d.items() if k != "B"})


@pytest.mark.parametrize("kw, match", [({"n_hidden": 0}, "n_hidden"), ({"gain": -1.0}, "gain"),
                                       ({"tol": math.nan}, "tol"), ({"sigmoid": "relu"}, "sigmoid"),
                                       ({"output": "x"}, "output"), ({"max_iter": 1.5}, "max_iter")])
def test_config_validation(kw, match):
    args = {"n_inputs": 2, "n_hidden": 2, **kw}
    with pytest.raises(ValueError, match=match):
        DynamicalConfig(**args)


def test_lms_config_validation():
    with pytest.raises(ValueError, match="mu2"):
        LmsConfig(0.1, -0.1, 0.0)
    with pytest.raises(ValueError, match="hidden_error"):
        LmsConfig(hidden_error="inverse")


def _check_against_finite_differences(net, z, start, grad, h, atol):
    """The gradient of the output in c, W and B against central differences of step h, from ``start``."""
    for name in ("c", "W", "B"):
        param = getattr(net, name).copy()
        fd = np.zeros_like(param)
        for idx in np.ndindex(param.shape):
            old = param[idx]
            param[idx] = old + h
            setattr(net, name, param)
            yp = net.output(z, start.copy())
            param[idx] = old - h
            setattr(net, name, param)
            ym = net.output(z, start.copy())
            param[idx] = old
            setattr(net, name, param)
            fd[idx] = (yp - ym) / (2 * h)
        np.testing.assert_allclose(grad[name], fd, rtol=1e-5, atol=atol, err_msg=name)


# -- the unrolled kernels against their definitions ------------------------------------------
def _gershgorin_lists(W, d):
    """The stability test's Gershgorin part in list form (rows, then columns), as the solver defines it."""
    WD = [[w * dj for w, dj in zip(row, d)] for row in W]
    n = len(d)
    return (all(WD[i][i] + sum(abs(WD[i][j]) for j in range(n) if j != i) < 1.0 for i in range(n))
            or all(WD[j][j] + sum(abs(WD[i][j]) for i in range(n) if i != j) < 1.0 for j in range(n)))


@pytest.mark.parametrize("sigmoid", ["atan", "bipolar"])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_kernels_equal_their_definitions_bit_for_bit(sigmoid, n):
    """g(u), g'(u) (on the scalar math functions), the read-out c . v and the Gershgorin verdict of the
    unrolled kernels against list comprehensions, sum() and the list form, on points both sides of the
    stability boundary. (Tuples of floats compare equal only if every float is equal; no -0.0 arises.)"""
    rng = np.random.default_rng(n)
    verdicts = set()
    for trial in range(300):
        net = _net(n=n, m=2, seed=trial, w_scale=rng.choice([0.01, 0.05, 1.0]), sigmoid=sigmoid)
        u = tuple(rng.normal(0, rng.choice([0.003, 0.03, 1.0]), n).tolist())
        f, k, s = net._f, net._k, net._s
        assert net._sigmoid(u, f, k, s) == tuple([s * f(k * x) for x in u])
        d = net._derivative(u, f, k, s)
        if sigmoid == "atan":
            assert d == tuple([s * k / (1.0 + (k * x) * (k * x)) for x in u])
        else:
            assert d == tuple([k * (1.0 - t * t) for t in map(f, [k * x for x in u])])
        assert net._dot(net._c, u).hex() == sum([c * x for c, x in zip(net.c.tolist(), u)]).hex()
        dk, verdict = net._stable(net._W, u, f, k, s)
        assert dk == d and bool(verdict) == _gershgorin_lists(net.W.tolist(), d)
        verdicts.add(bool(verdict))
    assert verdicts == {True, False}     # both branches were exercised


@pytest.mark.parametrize("output", ["state", "sigmoid"])
@pytest.mark.parametrize("sigmoid", ["atan", "bipolar"])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_fused_solve_equals_its_kernels_bit_for_bit(sigmoid, n, output):
    """The common-case solve (one call) against the kernels it fuses, in the order relax() used them:
    the input test, the relaxation (same iteration count), the Gershgorin verdict with g'(u*), g(u*)
    and the read-out, and the solve's record in the state; on nets where the fixed point converges,
    fails, or stops where Gershgorin cannot decide, and on inputs outside the clip."""
    rng = np.random.default_rng(10 * n + len(sigmoid) + len(output))
    seen = set()
    for trial in range(300):
        w = rng.choice([0.01, 0.05, 1.0, 20.0])
        net = _net(n=n, m=3, seed=trial, w_scale=w, sigmoid=sigmoid, output=output,
                   **({"gain": 1.0} if sigmoid == "bipolar" and trial % 2 else {}))
        z = tuple(rng.normal(0, rng.choice([0.01, 1.0, 3e6]), 3).tolist())
        u0 = tuple(rng.normal(0, 0.5, n).tolist())
        if n > 1 and trial % 4 == 0:
            # A contraction whose discs Gershgorin cannot place (|W D| row and column sums above 1):
            # one large and one tiny coupling, near u = 0 where g' is largest.
            top = net._k * (net._s if sigmoid == "atan" else 1.0)
            W = np.zeros((n, n))
            W[0, 1], W[1, 0] = 2.0 / top, 0.0025 / top
            net.W = W
            z, u0 = tuple(0.001 * x for x in z), (0.0,) * n
        cfg, f, k, s = net.config, net._f, net._k, net._s
        wabs = sum(abs(x) for row in net._W for x in row)
        eq = net.equilibrium(u0)
        before = {name: getattr(eq, name) for name in eq.__slots__ if name not in ("failure_log", "failure_reasons")}
        r = net._solve(net._W, net._B, net._c, z, eq, wabs)
        unchanged = {name: getattr(eq, name) for name in before} == before
        if not net._inside(z):
            assert r is None and unchanged
            seen.add("clip")
            continue
        u, it = net._relax(net._W, net._B, z, u0, f, k, s, cfg.tol, cfg.max_iter)
        if u is None:
            assert r == (None, None, None, it, None) and unchanged
            seen.add("no fixed point")
            continue
        d, verdict = net._stable(net._W, u, f, k, s)
        g = net._sigmoid(u, f, k, s)
        y = net._dot(net._c, u if output == "state" else g)
        if verdict:
            assert r.__class__ is float and r == y
            assert (eq._u, eq._g, eq._z, eq.iterations, eq.steps, eq.solves, eq.converged, eq.total_iterations,
                    eq.max_iterations) == (u, g, z, it, 0, 1, True, it, it)
            seen.add("gershgorin")
        else:
            assert r == (u, g, y, it, d) and unchanged
            seen.add("undecided")
        ref = net.equilibrium(u0)
        assert net.output(z, ref) == net.read(ref)
        if verdict or net._hurwitz_lists(net._W, d):
            assert ref._u == u and ref.iterations == it and ref.steps == 0 and net.read(ref) == y
    assert seen == {"clip", "no fixed point", "gershgorin"} | ({"undecided"} if n > 1 else set())
    eq = net.equilibrium()
    y = net.output_floats((0.1, 0.2, 0.3), eq)
    assert type(net.output_floats((math.nan, 0.2, 0.3), eq)) is float and eq.failures == 1 and net.read(eq) == y


def test_weights_are_read_only_arrays_and_assignment_checks_them():
    """The solver reads the weights as tuples: an in-place write to the arrays would be lost, so it is
    refused; assigning a whole array goes through the constructor's checks."""
    net = _net(n=2, m=3)
    for name in ("c", "W", "B"):
        with pytest.raises(ValueError):
            getattr(net, name)[0] = 1.0
    with pytest.raises(ValueError, match="W must have shape"):
        net.W = np.zeros((3, 3))
    with pytest.raises(ValueError, match="c must be finite"):
        net.c = [math.nan, 0.0]
    eq = net.equilibrium()
    y0 = net.output([0.2, -0.1, 0.4], eq)
    net.c = 2.0 * net.c
    assert net.read(eq) == 2.0 * y0 and net.to_dict()["c"] == net.c.tolist()


def _update_lists(c, W, B, dc, g, z, lam, a1, a2, a3):
    """(4.8)-(4.10) in list form with the bound check on the sums and maxima: the definition of the kernel."""
    new_c = [ci + a1 * x for ci, x in zip(c, dc)]
    new_W = [[w + a2 * li * gj for w, gj in zip(row, g)] for row, li in zip(W, lam)]
    total = sum(new_c) + sum([sum(row) for row in new_W])
    new_B = None
    if a3:
        new_B = [[b + a3 * li * zj for b, zj in zip(row, z)] for row, li in zip(B, lam)]
        total += sum([sum(row) for row in new_B])
    if not (math.isfinite(total) and max(map(abs, new_c)) <= 1e100
            and max([max(map(abs, row)) for row in new_W]) <= 1e100
            and (not a3 or max([max(map(abs, row)) for row in new_B]) <= 1e100)):
        return None
    return (tuple(new_c), tuple(map(tuple, new_W)), None if new_B is None else tuple(map(tuple, new_B)))


@pytest.mark.parametrize("n, m", [(1, 1), (2, 3), (3, 2)])
def test_update_kernel_equals_the_list_form_bit_for_bit(n, m):
    rng = np.random.default_rng(10 * n + m)
    net = _net(n=n, m=m)
    update = net._update
    for trial in range(300):
        c, W, B = (tuple(rng.normal(0, 1, n).tolist()), tuple(map(tuple, rng.normal(0, 1, (n, n)).tolist())),
                   tuple(map(tuple, rng.normal(0, 1, (n, m)).tolist())))
        dc, g, lam = (tuple(rng.normal(0, 1, n).tolist()) for _ in range(3))
        z = tuple(rng.normal(0, 1, m).tolist())
        a1, a2, a3 = (float(rng.choice([0.0, 1e-3, 1.0, 1e99, 1e200])) for _ in range(3))
        if trial % 7 == 0:
            c = (math.nan,) + c[1:]
        assert update(c, W, B, dc, g, z, lam, a1, a2, a3) == _update_lists(c, W, B, dc, g, z, lam, a1, a2, a3)


def test_a_net_survives_pickling_bit_for_bit():
    """Sweeps may send nets to other processes: the generated kernels are rebuilt, the weights kept."""
    import pickle
    net = _net(n=3, m=2, seed=3)
    net.W    # builds the read-only array copy, which must not come back writeable
    back = pickle.loads(pickle.dumps(net))
    assert back == net and not back.W.flags.writeable
    z = [0.3, -0.2]
    assert back.output(z, back.equilibrium()) == net.output(z, net.equilibrium())


@pytest.mark.parametrize("sigmoid", ["atan", "bipolar"])
def test_the_frozen_solver_is_the_solve_on_the_same_weights(sigmoid):
    """frozen_solver(): the weights compiled in as constants; every answer and every field of the state
    as output_floats gives them, through relaxations, unstable points, failures and clipped inputs."""
    rng = np.random.default_rng(7)
    for trial in range(60):
        net = _net(n=2 + trial % 2, m=3, seed=trial, w_scale=rng.choice([0.01, 1.0, 20.0]), sigmoid=sigmoid)
        solve = net.frozen_solver()
        mine, ref = net.equilibrium(), net.equilibrium()
        for k in range(20):
            z = tuple(rng.normal(0, rng.choice([0.01, 1.0, 3e6]), 3).tolist())
            if k == 7:
                z = (math.nan,) + z[1:]
            assert solve(z, mine).hex() == net.output_floats(z, ref).hex()
            assert all(getattr(mine, f) == getattr(ref, f) for f in Equilibrium.__slots__), (trial, k)
